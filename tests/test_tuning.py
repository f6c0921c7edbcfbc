"""``ppc-flight tune``: the tuned overrides reach the controller; a tuning writes its files,
resumes to more trials without redoing any, reruns a trial a kill interrupted, and its file is
what ``compare --tuned`` uses; bad options are one line."""

from __future__ import annotations

import contextlib
import math
import shutil

import numpy as np
import optuna
import pytest
from test_cli_bad_input import assert_one_line_error, run_cli

from ppc_flight.cli import main
from ppc_flight.core.schedules import StepSchedule
from ppc_flight.errors import ConfigError
from ppc_flight.harness import registry, tuning
from ppc_flight.harness.controllers import with_overrides
from ppc_flight.harness.experiment import Experiment
from ppc_flight.harness.tuning import (TuningSpec, read_tuned, run_tuning,
                                       tuned_file_name)
from ppc_flight.pendulum.config import load_config

TUNE = ["tune", "--problem", "pendulum", "--controller", "mppi", "--budget-ms", "4",
        "--seeds", "2", "--steps", "8", "--quiet"]


def _csv_rows(path):
    return path.read_text().strip().splitlines()[1:]


def test_overrides_reach_the_controllers_settings():
    cfg = load_config()
    setting = Experiment("pendulum", cfg).setting()
    std = np.asarray(setting.exploration_std)
    with contextlib.ExitStack() as stack:
        mppi = registry.build_controller("mppi", setting, 16, stack, {"sigma": [2.0],
                                                                      "temperature": 0.3})
        ppc = registry.build_controller("ppc", setting, None, stack,
                                        {"later_schedule": {"hold": 10, "every": 7}})
    later = mppi.later_planner
    assert later.config.temperature == 0.3
    np.testing.assert_allclose(later.scale, 2.0 * std)
    np.testing.assert_array_equal(ppc.later_planner.rho, StepSchedule(hold=10, every=7)
                                  .rho_sequence(cfg.planner.iterations_later))
    with pytest.raises(ConfigError, match="no field 'sigmas'"):
        with_overrides(registry.controller("mppi").settings, {"sigmas": [1.0]})


@pytest.mark.parametrize("problem, config, smoothed", [("pendulum", None, True),
                                                      ("carhill", "hard", False)])
def test_ppc_searches_the_smoothing_only_where_the_walk_rejects_at_the_box(problem, config,
                                                                          smoothed):
    """car-hill ``hard`` reflects its later walk at the control box (smoothed increments would not
    be symmetric there): no window is drawn and every drawn setting builds."""
    setting = Experiment(problem, registry.problem(problem).load_config(config)).setting()
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    for _ in range(8):
        trial = study.ask()
        overrides = registry.controller("ppc").search(trial, setting.planner,
                                                      len(setting.exploration_std))
        planner = with_overrides(setting.planner, overrides)
        assert ("smoothing" in trial.params) == smoothed
        window = planner.later_same.proposal_smoothing
        assert window == (trial.params["smoothing"] if smoothed else 1)
        study.tell(trial, 0.0)


@pytest.mark.parametrize("problem, task", [("carhill", "success"), ("pendulum", "success"),
                                           ("f16", "ok")])
def test_a_trial_must_achieve_the_task_on_every_tuning_seed(problem, task):
    """The task rate is the problem's own success; a trial with one failed episode scores inf
    although its cost is the lowest."""
    entry = registry.problem(problem)
    metric, required = tuning.objective_metric(entry), tuning.task_metric(entry)
    assert required.key == task
    ok = {"status": "ok", "step_ms": [1.0, 1.0]}
    cheap = {**ok, metric.key: 1.0, task: True}
    short = {**ok, metric.key: 0.5, task: False}
    if problem == "f16":            # ok is the status itself, which every trial must have
        return
    assert tuning.trial_value([cheap, cheap], metric, 10.0, required) == 1.0
    assert tuning.trial_value([cheap, short], metric, 10.0, required) == math.inf
    assert tuning.trial_value([cheap, short], metric, 10.0) == 0.75


@pytest.fixture
def any_compute(monkeypatch):
    """Trials within any compute and whatever their episodes achieve (what these tests check
    depends neither on the load of the machine nor on 8-step episodes swinging the pendulum up;
    the budget rule is ``trial_value``'s doctest, the task rule the test above)."""
    monkeypatch.setattr(tuning, "BUDGET_TOLERANCE", math.inf)
    monkeypatch.setattr(tuning, "task_metric", lambda entry: None)


def test_tune_writes_resumes_and_compare_uses_its_file(tmp_path, any_compute):
    out = tmp_path / "tune"
    assert main(TUNE + ["--trials", "1", "--out", str(out)]) == 0
    first = _csv_rows(out / "trials.csv")
    assert len(first) == 1
    assert main(TUNE + ["--trials", "2", "--out", str(out)]) == 0
    rows = _csv_rows(out / "trials.csv")
    # the resumed trial keeps its row; the columns of the parameters drawn later stay empty
    assert len(rows) == 2 and rows[0].rstrip(",") == first[0]
    study = optuna.load_study(study_name="tune", storage=f"sqlite:///{out / 'study.db'}")
    defaults, drawn = study.trials
    assert defaults.user_attrs["defaults"] and defaults.params == {}
    assert defaults.user_attrs["overrides"] == {}
    assert set(drawn.params) >= {"temperature", "smoothing", "replicates", "iterations"}
    doc = read_tuned(out / "tuned.toml")
    assert doc["provenance"]["trials"] == 2 and doc["provenance"]["tuning_seeds"] == "1000-1001"
    best = min(study.trials, key=lambda t: t.value)
    assert doc["provenance"]["best_trial"] == best.number
    chosen = tuning.adopted([t for t in study.trials if math.isfinite(t.value)])
    kept = best.number != 0 and best.value > defaults.value * (1 - tuning.ADOPT_MARGIN)
    assert chosen.number == (0 if kept or best.number == 0 else best.number)
    assert doc["provenance"]["chosen_trial"] == chosen.number
    assert doc["provenance"]["defaults_kept"] == (chosen.number == 0)
    assert doc.get("overrides", {}) == chosen.user_attrs["overrides"]
    tuned = tmp_path / "tuned"
    tuned.mkdir()
    shutil.copy(out / "tuned.toml", tuned / tuned_file_name("pendulum", "swingup", "mppi"))
    cmp = tmp_path / "cmp"
    assert main(["compare", "--problem", "pendulum", "--controllers", "mppi", "--budget-ms", "4",
                 "--seeds", "1", "--steps", "4", "--tuned", str(tuned), "--out", str(cmp),
                 "--quiet"]) == 0
    table = (cmp / "compare.md").read_text()
    assert ("defaults kept after" if chosen.number == 0 else "tuned:") + \
        " 2 trials (tpe), seeds 1000-1001, 4 ms" in table
    assert '"tuned"' in (cmp / "compare_config.json").read_text()


def test_a_trial_interrupted_by_a_kill_runs_again(tmp_path, any_compute):
    experiment = Experiment("pendulum", load_config(), steps=6)
    spec = TuningSpec("cem", 4.0, 2, (1000,))
    study = optuna.create_study(study_name="tune", storage=f"sqlite:///{tmp_path / 'study.db'}",
                                direction="minimize")
    killed = study.ask({"elite_fraction": optuna.distributions.FloatDistribution(0.02, 0.5,
                                                                                  log=True)})
    result = run_tuning(experiment, spec, tmp_path, label="swingup", progress=False)
    study = optuna.load_study(study_name="tune", storage=f"sqlite:///{tmp_path / 'study.db'}")
    states = [t.state for t in study.trials]
    assert states == [optuna.trial.TrialState.FAIL] + [optuna.trial.TrialState.COMPLETE] * 2
    rerun = [t for t in study.trials if t.params]
    assert rerun[1].params["elite_fraction"] == killed.params["elite_fraction"]
    assert sum(bool(t.user_attrs.get("defaults")) for t in study.trials) == 1
    assert result["provenance"]["trials"] == 2


@pytest.mark.slow
def test_trials_on_a_dask_cluster_score_as_in_process(tmp_path, monkeypatch):
    """The same knob (calibration fixed here; it is measured compute otherwise), the same trials:
    a LocalCluster of two workers gives every trial the objective the process gives it."""
    monkeypatch.setattr(tuning, "calibrate_controller", lambda *a, **k: {"units": 24})
    monkeypatch.setattr(tuning, "task_metric", lambda entry: None)   # 6 steps swing nothing up
    experiment = Experiment("pendulum", load_config(), steps=6)
    spec = TuningSpec("mppi", 4.0, 3, (1000, 1001))
    values = []
    for folder, scheduler in (("here", None), ("dask", "local")):
        run_tuning(experiment, spec, tmp_path / folder, label="swingup", workers=2,
                   scheduler=scheduler, progress=False)
        study = optuna.load_study(study_name="tune",
                                  storage=f"sqlite:///{tmp_path / folder / 'study.db'}")
        values.append([t.value for t in study.trials])
    assert len(values[0]) == 3 and all(math.isfinite(v) for v in values[0])
    assert values[0] == values[1]


@pytest.mark.parametrize("argv, needles", [
    (["--trials", "0"], ["--trials", "0"]),
    (["--trials", "2", "--seed0", "3"], ["tuning seeds 3-4", "evaluation seeds"]),
])
def test_bad_tune_options_are_one_line(argv, needles, tmp_path):
    assert_one_line_error(run_cli(*TUNE, *argv, "--out", str(tmp_path / "t")), *needles)


def test_every_shipped_tuned_file_applies_to_its_controller():
    from importlib import resources

    files = [p for p in resources.files(tuning.TUNED_PACKAGE).iterdir() if p.name.endswith(".toml")]
    assert files
    for path in files:
        doc = read_tuned(path)
        p = doc["provenance"]
        assert path.name == tuned_file_name(p["problem"], p["config"], p["controller"])
        entry, spec = registry.problem(p["problem"]), registry.controller(p["controller"])
        base = entry.load_config(p["config"]).planner if spec.configured else spec.settings
        tuned = with_overrides(base, doc["overrides"])
        # a tuning whose best trial is the controller's own settings ships them unchanged
        assert (tuned == base) == bool(p.get("defaults_kept")), path.name
