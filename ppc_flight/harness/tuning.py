"""Tuning a controller's own hyperparameters on a problem at a compute budget (``ppc-flight tune``).

The protocol is the same for every controller, so a comparison of tuned controllers is fair:

* **trials**: ``trials`` trials, the first of them the controller's own settings untouched (so
  that a tuned setting is one that beat the defaults on the tuning seeds by a margin), the
  others draws from the controller's search space
  (:attr:`~ppc_flight.harness.controllers.ControllerSpec.search`) by an optuna sampler (TPE by
  default; random; CMA-ES where the ``cmaes`` package is installed), seeded per trial from
  ``sampler_seed`` and the trial's number, so a resumed tuning draws what an uninterrupted one
  would have drawn from the same results;
* **one trial**: the controller with the trial's overrides is calibrated to ``budget_ms`` per
  control step (its knob, :mod:`ppc_flight.baselines.budget`: a setting that costs more per unit
  gets fewer units), then runs one episode on each **tuning seed** (by default
  ``TUNING_SEED0 ..``, apart from the evaluation seeds ``0 ..`` of ``run`` and ``compare``), on
  worker processes or on the Dask cluster of ``sweep`` (``--scheduler``);
* **the objective**: the mean over the tuning seeds of the problem's first plotted mean metric
  (:func:`objective_metric`; car-hill and the pendulum: the closed-loop cost, the F-16: the rms
  vertical deviation), lower is better; a trial with an episode that ended in a terminal status
  (not ``ok``, or ``running`` for a record that keeps the loop's status), that failed the task
  (the problem's first plotted rate, :func:`task_metric`; car-hill and the pendulum: success)
  or whose metric is missing scores ``inf``, and so does one whose median measured compute per
  later step exceeds the budget by more than ``BUDGET_TOLERANCE`` (a setting cannot win by
  overspending);
* **storage** (``out``): ``study.db`` (optuna's SQLite storage: a re-run continues to ``trials``
  finished trials; a trial a kill interrupted is marked failed and its parameters run again),
  ``tune_config.json`` (what the trials belong to; a re-run into the same folder must match it),
  ``trials.csv`` (one row per trial: parameters, knob, measured ms/step, objective) and
  ``tuned.toml``, the adopted trial's overrides with their provenance, rewritten after every
  trial: the best trial where it beats the defaults by more than ``ADOPT_MARGIN`` (1 %) of their
  objective, else the defaults (:func:`adopted`).

``ppc-flight compare`` reads tuned files from ``ppc_flight/configs/tuned/`` by default
(:func:`shipped`): a file made by this module, copied there under
``<problem>-<config>-<controller>.toml``.  The objective depends on measured compute (the
calibrated knob), so two tunings on different machines may pick different settings.
"""

from __future__ import annotations

import contextlib
import csv
import datetime
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ppc_flight.core.episode import OK
from ppc_flight.core.loop import RUNNING
from ppc_flight.errors import PPCInputError
from ppc_flight.harness import registry
from ppc_flight.harness.comparison import calibrate_controller
from ppc_flight.harness.experiment import Experiment, check_out_dir
from ppc_flight.harness.problem import CALIBRATION_SEED, Metric
from ppc_flight.util.io import atomic_file
from ppc_flight.util.procpool import run_all
from ppc_flight.util.progress import Progress

#: the first tuning seed (tuning seeds ``TUNING_SEED0 + i``; evaluation seeds are ``0 ..``)
TUNING_SEED0 = 1000
#: the samplers of ``--sampler``
SAMPLERS = ("tpe", "random", "cmaes")
#: how far a trial's median compute per later step may exceed the budget
BUDGET_TOLERANCE = 0.10
#: the folder of the shipped tuned settings inside the package
TUNED_PACKAGE = "ppc_flight.configs.tuned"


@dataclass(frozen=True)
class TuningSpec:
    """One tuning: ``controller`` at ``budget_ms`` per control step, ``trials`` trials on the
    tuning ``seeds``, drawn by ``sampler`` from ``sampler_seed``."""

    controller: str
    budget_ms: float
    trials: int
    seeds: tuple[int, ...]
    sampler: str = "tpe"
    sampler_seed: int = 0


def objective_metric(entry) -> Metric:
    """The problem's first plotted metric that is a mean with lower better: what tuning
    minimises."""
    for key in entry.plotted:
        metric = entry.metric(key)
        if metric.kind == "mean" and metric.lower_is_better:
            return metric
    raise PPCInputError(f"problem {entry.name} plots no mean metric that is lower-is-better "
                        f"(plotted: {', '.join(entry.plotted)}), so it cannot be tuned")


def task_metric(entry) -> Metric | None:
    """The problem's first plotted rate with higher better (car-hill and the pendulum: success;
    the F-16: ok): what every episode of a tuning trial must achieve, None where none is plotted.
    A cost alone can prefer a setting that never completes the task (a car that stays short of
    the goal pays about what one that reaches it pays on the way)."""
    for key in entry.plotted:
        metric = entry.metric(key)
        if metric.kind == "rate" and not metric.lower_is_better:
            return metric
    return None


def median_later_ms(records: list[dict]) -> float | None:
    """The median compute (ms) of the later control steps of ``records``."""
    later = [t for r in records for t in r["step_ms"][1:]]
    return float(np.median(later)) if later else None


def trial_value(records: list[dict], metric: Metric, budget_ms: float,
                task: Metric | None = None) -> float:
    """The mean of ``metric`` over ``records``; ``inf`` where an episode failed, lacks it or (with
    a ``task`` rate) did not achieve the task, or where the median compute per later step
    exceeds ``budget_ms`` by more than ``BUDGET_TOLERANCE``.

    >>> m = Metric("cost", "cost", "mean")
    >>> ok = [{"status": "ok", "cost": 2.0, "step_ms": [9.0, 10.0]},
    ...       {"status": "ok", "cost": 4.0, "step_ms": [9.0, 10.9]}]
    >>> trial_value(ok, m, 10.0), trial_value(ok, m, 9.0)
    (3.0, inf)
    >>> trial_value(ok[:1] + [{"status": "non_finite", "cost": 0.0, "step_ms": [1.0]}], m, 10.0)
    inf
    >>> trial_value([dict(ok[0], status="running")], m, 10.0)     # all steps run (car-hill)
    2.0
    >>> task = Metric("success", "success", "rate", lower_is_better=False)
    >>> trial_value([dict(ok[0], success=True), dict(ok[1], success=False)], m, 10.0, task)
    inf
    """
    values = [metric.value(r) for r in records]
    if any(r["status"] not in (OK, RUNNING) for r in records) or any(
            v is None or not math.isfinite(v) for v in values):
        return math.inf
    if task is not None and not all(task.value(r) for r in records):
        return math.inf
    median_ms = median_later_ms(records)
    if median_ms is not None and median_ms > (1 + BUDGET_TOLERANCE) * budget_ms:
        return math.inf
    return float(np.mean(values))


def sampler(name: str, seed: int):
    """The optuna sampler ``name`` (:data:`SAMPLERS`) seeded with ``seed``."""
    import optuna

    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed)
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if name == "cmaes":
        try:
            import cmaes  # noqa: F401  (optuna's CMA-ES sampler needs it)
        except ImportError:
            raise PPCInputError("--sampler cmaes needs the cmaes package (pip install cmaes)") \
                from None
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    raise PPCInputError(f"--sampler = {name!r}: allowed {', '.join(SAMPLERS)}")


def _episode(experiment: Experiment, controller: str, units: int, seed: int) -> dict:
    record = experiment.episode(controller, units, seed)
    return {"seed": seed, **record}


def _trial_rows(study) -> list[dict]:
    rows = []
    for t in study.trials:
        rows.append({"trial": t.number, "state": t.state.name, "objective": t.value,
                     "defaults": bool(t.user_attrs.get("defaults")),
                     "units": t.user_attrs.get("units"),
                     "median_step_ms": t.user_attrs.get("median_step_ms"),
                     **{f"param_{k}": v for k, v in sorted(t.params.items())}})
    return rows


def _write_results(study, experiment: Experiment, spec: TuningSpec, label: str, objective: str,
                   out: Path) -> dict | None:
    import optuna

    rows = _trial_rows(study)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with atomic_file(out / "trials.csv") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    finite = [t for t in done if math.isfinite(t.value)]
    if not finite:
        return None
    best = min(finite, key=lambda t: t.value)
    chosen = adopted(finite)
    seeds = spec.seeds
    result = {
        "provenance": {
            "problem": experiment.problem, "config": label, "controller": spec.controller,
            "budget_ms": spec.budget_ms, "trials": len(done), "sampler": spec.sampler,
            "sampler_seed": spec.sampler_seed, "tuning_seeds": f"{seeds[0]}-{seeds[-1]}",
            "objective": objective,
            "best_trial": best.number, "best_objective": best.value,
            "adopt_margin": ADOPT_MARGIN, "chosen_trial": chosen.number,
            "defaults_kept": bool(chosen.user_attrs.get("defaults")),
            "units_at_budget": chosen.user_attrs["units"],
            "median_step_ms": chosen.user_attrs["median_step_ms"],
            "date": datetime.date.today().isoformat(),
            "ppc_flight": _version()},
        "overrides": chosen.user_attrs["overrides"]}
    with atomic_file(out / "tuned.toml") as fh:
        fh.write(to_toml(result))
    return result


#: how much better than the controller's own settings (trial 0) the best trial's objective must
#: be, relative to the defaults', for it to be shipped instead of them: a gain within the noise of
#: a few tuning seeds is not one
ADOPT_MARGIN = 0.01


def adopted(trials: list) -> "optuna.trial.FrozenTrial":
    """The trial a tuning ships, of its finished ``trials`` with a finite objective: the best one
    where it beats the defaults' objective by more than :data:`ADOPT_MARGIN` of it, else the
    defaults (the best one when the defaults did not finish).

    >>> from types import SimpleNamespace as T
    >>> trials = [T(number=0, value=2.0, user_attrs={"defaults": True}),
    ...           T(number=1, value=1.99, user_attrs={}), T(number=2, value=2.5, user_attrs={})]
    >>> adopted(trials).number, adopted(trials[:1] + [T(number=3, value=1.9, user_attrs={})]).number
    (0, 3)
    """
    best = min(trials, key=lambda t: t.value)
    defaults = [t for t in trials if t.user_attrs.get("defaults")]
    if defaults and best.value > defaults[0].value - ADOPT_MARGIN * abs(defaults[0].value):
        return defaults[0]
    return best


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ppc-flight")
    except PackageNotFoundError:
        return "unknown"


def to_toml(result: dict) -> str:
    """A tuned-settings document (``provenance`` and ``overrides`` tables) as TOML text.

    >>> print(to_toml({"provenance": {"trials": 2}, "overrides": {"a": [1.5], "s": {"b": "x"}}}))
    [provenance]
    trials = 2
    <BLANKLINE>
    [overrides]
    a = [1.5]
    <BLANKLINE>
    [overrides.s]
    b = "x"
    <BLANKLINE>
    """
    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(float(v)) if isinstance(v, float) else str(v)
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(f"cannot write {v!r} as TOML")

    def table(name: str, d: dict) -> list[str]:
        lines = [f"[{name}]"] + [f"{k} = {value(v)}" for k, v in d.items()
                                 if not isinstance(v, dict) and v is not None]
        for k, v in d.items():
            if isinstance(v, dict):
                lines += [""] + table(f"{name}.{k}", v)
        return lines

    lines: list[str] = []
    for name, d in result.items():
        lines += table(name, d) + [""]
    return "\n".join(lines)


def run_tuning(experiment: Experiment, spec: TuningSpec, out: str | Path, *, label: str,
               workers: int = 1, scheduler: str | None = None,
               progress: bool = True) -> dict | None:
    """Run (or resume) the tuning ``spec`` into ``out`` (module docstring); returns the tuned
    document (None while no trial has a finite objective).  ``label`` names the configuration.
    A trial's episodes run on ``workers`` processes, or with ``scheduler`` on a Dask cluster
    (``sweep``'s: ``"local"``, a LocalCluster of ``workers`` processes, or a running scheduler,
    :func:`~ppc_flight.sweep.runner.dask_client`); the records are the same either way."""
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            def episodes(tasks):
                return list(run_all([(_episode, task) for task in tasks], workers))
        else:
            from ppc_flight.sweep.runner import dask_client

            client = stack.enter_context(dask_client(scheduler, workers, 1))

            def episodes(tasks):
                return client.gather(client.map(_episode, *zip(*tasks), pure=False))
        return _tune(experiment, spec, Path(out), label, episodes, progress)


def _objective_text(metric: Metric, task: Metric | None) -> str:
    """What a tuning minimises, in words: ``mean cost over the tuning seeds, each with success``."""
    text = f"mean {metric.key} over the tuning seeds"
    return text if task is None else f"{text}, each with {task.key}"


def _tune(experiment: Experiment, spec: TuningSpec, out: Path, label: str, episodes,
          progress: bool) -> dict | None:
    """:func:`run_tuning` with ``episodes(tasks) -> records``, ``tasks`` a list of
    :func:`_episode` argument tuples."""
    import optuna

    entry = experiment.entry
    controller = registry.controller(spec.controller, "--controller")
    if controller.search is None:
        raise PPCInputError(f"--controller {spec.controller}: it names no hyperparameters to tune")
    metric = objective_metric(entry)
    task = task_metric(entry)
    objective = _objective_text(metric, task)
    if set(spec.seeds) & set(range(entry.compare.seeds)):
        raise PPCInputError(f"--seed0 {spec.seeds[0]}: the tuning seeds {spec.seeds[0]}-"
                            f"{spec.seeds[-1]} overlap the evaluation seeds 0-"
                            f"{entry.compare.seeds - 1}")
    out.mkdir(parents=True, exist_ok=True)
    check_out_dir(out / "tune_config.json",
                  {**experiment.fingerprint(), "controller": spec.controller,
                   "budget_ms": spec.budget_ms, "seeds": list(spec.seeds),
                   "sampler": spec.sampler, "sampler_seed": spec.sampler_seed,
                   "objective": objective}, "a tuning")
    setting = experiment.setting()
    base = setting.planner if controller.configured else controller.settings
    nu = len(setting.exploration_std)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(study_name="tune", storage=f"sqlite:///{out / 'study.db'}",
                                direction="minimize", load_if_exists=True,
                                sampler=sampler(spec.sampler, spec.sampler_seed))
    for stale in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(stale.number, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(stale.params)
    finished = sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    label_bar = f"tune[{experiment.problem} {spec.controller}@{spec.budget_ms:g}]"
    with Progress(spec.trials, label_bar, enabled=progress and finished < spec.trials,
                  initial=min(finished, spec.trials)) as bar:
        while finished < spec.trials:
            if not any(t.user_attrs.get("defaults") for t in study.trials
                       if t.state == optuna.trial.TrialState.COMPLETE):
                trial, overrides = None, {}     # the controller's own settings, untouched
            else:
                study.sampler = sampler(spec.sampler, spec.sampler_seed + len(study.trials))
                trial = study.ask()
                overrides = controller.search(trial, base, nu)
            tuned = Experiment(experiment.problem, experiment.config, experiment.scenario,
                               experiment.steps, {**experiment.tuned, spec.controller: overrides})
            cal = calibrate_controller(tuned, spec.controller, spec.budget_ms)
            records = episodes([(tuned, spec.controller, cal["units"], s) for s in spec.seeds])
            value = trial_value(records, metric, spec.budget_ms, task)
            attrs = {"overrides": overrides, "units": cal["units"],
                     "median_step_ms": median_later_ms(records), "defaults": trial is None}
            if trial is None:
                study.add_trial(optuna.trial.create_trial(value=value, user_attrs=attrs))
                number = len(study.trials) - 1
            else:
                for key, attr in attrs.items():
                    trial.set_user_attr(key, attr)
                study.tell(trial, value)
                number = trial.number
            finished += 1
            _write_results(study, experiment, spec, label, objective, out)
            bar.update(1, f"trial {number}: {metric.key} {value:.4g}")
    return _write_results(study, experiment, spec, label, objective, out)


def tuned_file_name(problem: str, config: str, controller: str) -> str:
    """``<problem>-<config>-<controller>.toml``, the name of a shipped tuned file."""
    return f"{problem}-{config}-{controller}.toml"


def read_tuned(path) -> dict:
    """A tuned-settings document (``provenance``, ``overrides``) from a TOML file."""
    import tomllib

    with open(path, "rb") if isinstance(path, (str, Path)) else path.open("rb") as fh:
        doc = tomllib.load(fh)
    if not isinstance(doc.get("overrides"), dict) or not isinstance(doc.get("provenance"), dict):
        raise PPCInputError(f"{path}: a tuned-settings file has [provenance] and [overrides]")
    return doc


def shipped(problem: str, config: str, controllers) -> dict[str, dict]:
    """The shipped tuned documents of ``controllers`` on ``problem`` under ``config`` (controller
    name -> document; controllers without one are absent)."""
    folder = resources.files(TUNED_PACKAGE)
    out = {}
    for name in controllers:
        path = folder / tuned_file_name(problem, config, name)
        if path.is_file():
            out[name] = read_tuned(path)
    return out


def describe(document: dict | None) -> str:
    """How a controller's settings were found, for tables: ``defaults``, e.g. ``tuned: 20
    trials (tpe), seeds 1000-1004, 20 ms``, or ``defaults kept after 20 trials ...`` where no
    trial beat the controller's own settings by the margin (:func:`adopted`)."""
    if document is None:
        return "defaults"
    p = document["provenance"]
    found = "defaults kept after" if p.get("defaults_kept") else "tuned:"
    return (f"{found} {p['trials']} trials ({p['sampler']}), seeds {p['tuning_seeds']}, "
            f"{p['budget_ms']:g} ms")
