"""A problem under one configuration, ready to run episodes; and one controller's closed-loop
experiment over seeds (``ppc-flight run``), resumable.

:class:`Experiment` is the picklable shape every consumer of the registry uses (the comparison,
the sweep's tasks, ``run``): a registered problem's name, its config, its scenario and the episode
length.  :meth:`Experiment.episode` runs one controller on one seed -- with its knob fixed, or
planning every step against a wall-clock deadline, or redoing the work an earlier episode's steps
logged (:class:`StepBudget`) -- and adds to the problem's record what each step cost:
``work`` (the planner's work per step, :attr:`~ppc_flight.core.planner.Plan.work`), ``step_cpu_ms``
(process CPU time), ``load`` (the one-minute load average at the step's end) and ``converged``
(a gradient method that stopped early, converged).  :meth:`Experiment.measure` times an episode
for the budget calibration, :meth:`Experiment.measure_rollouts` counts its rollouts;
:meth:`Experiment.fingerprint` is what its records depend on;
:meth:`Experiment.setting` is the setting its controllers are built from; :func:`check_models`
measures the optional models that controllers plan on against the kernel, once per command,
before any run.

``run_experiment(experiment, controller, units, seeds, out)`` writes into ``out``:

* ``experiment.json`` -- the fingerprint and the controller; a re-run into the same folder must
  match it;
* ``runs.jsonl`` -- one record per seed, appended as each episode finishes (a re-run skips them);
* ``episodes/seed-<s>/steps.jsonl`` -- for a problem whose episodes resume mid-way (``resumable``):
  the episode in progress, step by step, so that Ctrl-C or a kill at any moment loses nothing (a
  re-run replays it bit-identically and goes on); removed when the episode's record is written;
* ``summary.json`` -- the problem's metrics over the seeds with their 95 % intervals
  (:mod:`ppc_flight.harness.summary`), rewritten atomically after every episode;
* ``episodes.png`` -- the problem's figure of the episodes, where it has one.

Seeds are independent, so results do not depend on the number of workers; one worker runs in
this process.
"""

from __future__ import annotations

import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ppc_flight.core.controller import deadlines, logged_work
from ppc_flight.core.model import GAP_DRAWS, check_optional_model
from ppc_flight.core.setting import Setting
from ppc_flight.core.step_log import StepLog
from ppc_flight.errors import PPCInputError
from ppc_flight.harness import registry
from ppc_flight.harness.problem import CALIBRATION_SEED, Problem
from ppc_flight.harness.summary import summarise
from ppc_flight.util.io import JsonLines, read_json, write_json_atomic
from ppc_flight.util.procpool import run_all
from ppc_flight.util.progress import Progress
from ppc_flight.util.validation import to_dict


#: the key of a controller's overrides that scales the problem's inverse temperature (a factor on
#: the configured value of the field :attr:`~ppc_flight.harness.problem.Problem.inverse_temperature`
#: names; ``ppc-flight tune`` searches it for PPC)
INVERSE_TEMPERATURE = "inverse_temperature_factor"


@dataclass(frozen=True)
class StepBudget:
    """How an episode's controller spends each step, besides its knob: ``deadline_ms`` a
    wall-clock budget per later control step (the first gets ``FIRST_FACTOR`` times it; the
    planners stop there, :class:`~ppc_flight.core.planner.Budget`), or ``work`` the logged work
    of every step of an earlier episode (``record["work"]``), redone exactly: that episode again,
    bit for bit, whatever the clock says now."""

    deadline_ms: float | None = None
    work: tuple[tuple[int, ...], ...] | None = None

    def hook(self):
        """The controller's budget hook (:mod:`ppc_flight.core.controller`), None for neither."""
        from ppc_flight.harness.controllers import FIRST_FACTOR

        if self.work is not None:
            return logged_work(list(self.work))
        if self.deadline_ms is not None:
            later = self.deadline_ms / 1e3
            return deadlines(FIRST_FACTOR * later, later)
        return None


class _Recorder:
    """A controller that keeps every decision it returns, planned or replayed (what each step
    cost), and plans within a budget hook; everything else is the controller's own."""

    def __init__(self, controller, budgets):
        if budgets is not None:
            if not hasattr(controller, "with_budgets"):
                raise PPCInputError(f"{type(controller).__name__} cannot plan against a deadline "
                                    "(no with_budgets): use --budget-mode calibrated")
            controller = controller.with_budgets(budgets)
        self.controller, self.decisions = controller, []

    def _kept(self, decision):
        self.decisions.append(decision)
        return decision

    def start(self, y0, rng):
        return self._kept(self.controller.start(y0, rng))

    def step(self, previous, y, rng):
        return self._kept(self.controller.step(previous, y, rng))

    def replay(self, previous, y, taken, rng):
        return self._kept(self.controller.replay(previous, y, taken, rng))

    def warm_up(self, y0):
        self.controller.warm_up(y0)

    def costs(self) -> dict:
        """Per step: ``work``, ``step_cpu_ms``, ``load``, ``converged``."""
        d = self.decisions
        return {"work": [list(getattr(x.plan, "work", ())) for x in d],
                "step_cpu_ms": [getattr(x, "cpu_s", 0.0) * 1e3 for x in d],
                "load": [getattr(x, "load", 0.0) for x in d],
                "converged": [bool(getattr(x.plan, "converged", False)) for x in d]}


@dataclass(frozen=True)
class Experiment:
    """A registered ``problem`` (its name) under ``config``, on ``scenario`` (problems with
    scenarios; None: the problem's default), episodes of ``steps`` control steps (None: the
    config's), each controller with its ``tuned`` overrides (controller name -> overrides,
    :func:`~ppc_flight.harness.controllers.with_overrides`; absent: its defaults).  Picklable: a
    worker looks the problem up by name."""

    problem: str
    config: Any
    scenario: Any = None
    steps: int | None = None
    tuned: dict = field(default_factory=dict)

    @property
    def entry(self) -> Problem:
        """The problem's registry entry."""
        return registry.problem(self.problem)

    def fingerprint(self) -> dict:
        """What the episodes depend on besides the controller and the seed (JSON-ready)."""
        out = {"problem": self.problem, "config": to_dict(self.config)}
        if self.scenario is not None:
            out["scenario"] = self.entry.scenarios.to_dict(self.scenario)
        if self.steps is not None:
            out["steps"] = self.steps
        if self.tuned:
            out["tuned"] = self.tuned
        return out

    def episode(self, controller: str, units: int | None, seed: int, *,
                steps: int | None = None, log: StepLog | None = None,
                budget: StepBudget | None = None) -> dict:
        """Controller ``controller`` with ``units`` of its knob (None: PPC as configured) on seed
        ``seed``, each step within ``budget`` (None: the knob alone): the problem's episode
        record with what each step cost (module docstring); ``log`` a step log (``resumable``
        problems)."""
        recorders = []
        overrides = dict(self.tuned.get(controller) or {})
        factor = overrides.pop(INVERSE_TEMPERATURE, None)

        def build(setting, stack):
            built = registry.build_controller(controller, setting, units, stack, overrides)
            recorders.append(_Recorder(built, budget.hook() if budget is not None else None))
            return recorders[-1]

        entry = self.entry
        config = self.config if factor is None else self.scaled_inverse_temperature(factor)
        record = entry.episode(config, build, seed,
                               steps=self.steps if steps is None else steps,
                               scenario=self.scenario, log=log)
        return {**record, **recorders[-1].costs()}

    def scaled_inverse_temperature(self, factor: float):
        """The config with the problem's inverse-temperature field times ``factor`` (a one-line
        PPCInputError for a problem that names none)."""
        from ppc_flight.sweep.spec import point_config

        path = self.entry.inverse_temperature
        if path is None:
            raise PPCInputError(f"problem {self.problem} names no inverse-temperature field, so "
                                f"{INVERSE_TEMPERATURE} does not apply to it")
        tree = to_dict(self.config)
        value = tree
        for part in path.split("."):
            value = value[part]
        return point_config(tree, {path: float(factor) * value}, type(self.config))

    def measure(self, controller: str, units: int) -> float:
        """Median wall time (s) of the later steps of an episode on the calibration seed (the
        problem's ``calibration_steps`` long; None: a whole episode, what the budget is met on):
        what a budget calibration measures."""
        record = self.episode(controller, units, CALIBRATION_SEED,
                              steps=self.entry.calibration_steps)
        return float(np.median(record["step_ms"][1:])) / 1e3

    def measure_rollouts(self, controller: str, units: int) -> float:
        """Median rollouts per later step of the episode :meth:`measure` runs: what a calibration
        to a budget of rollouts measures (no clock: the same on any machine)."""
        record = self.episode(controller, units, CALIBRATION_SEED,
                              steps=self.entry.calibration_steps)
        return float(np.median(record["rollouts"][1:]))

    def setting(self) -> Setting:
        """The :class:`~ppc_flight.core.setting.Setting` the episodes build their controllers
        from (the calibration seed's): an episode started and stopped when it builds its
        controller."""
        found = []

        def build(setting, stack):
            found.append(setting)
            raise _SettingFound

        try:
            self.entry.episode(self.config, build, CALIBRATION_SEED, steps=1,
                               scenario=self.scenario)
        except _SettingFound:
            return found[0]
        raise PPCInputError(f"problem {self.problem}: its episode ran without building a "
                            "controller")


class _SettingFound(Exception):
    """Stops the episode :meth:`Experiment.setting` starts, once it holds the setting."""


def check_models(experiment: Experiment, controllers) -> list[dict]:
    """The optional models of the horizon problem that ``controllers`` plan on (their
    ``requires``: NMPC the CasADi model, iLQR the stages), each measured against the kernel on
    the experiment's setting (the first and the later horizons' problems), on
    :data:`~ppc_flight.core.model.GAP_DRAWS` seeded draws: states from the filter's prior,
    controls uniform in the control box (half of them) or around the first horizon's start with
    the exploration std (the other half: plans a controller tries, where a model that survives
    only moderate controls is still compared).  Returns ``[{"model", "controllers", "gap",
    "draws", "disagreements", "approximate"}]`` of the problem with the larger gap.  A model beyond rounding
    that is not declared approximate is a one-line ProblemContractError
    (:func:`~ppc_flight.core.model.check_optional_model`); a declared approximate one's gap is one
    line on stderr."""
    needs: dict[str, list[str]] = {}
    for name in controllers:
        for model in registry.controller(name).requires:
            needs.setdefault(model, []).append(name)
    if not needs:
        return []
    setting = experiment.setting()
    first, later = setting.problems
    rng = np.random.default_rng(CALIBRATION_SEED)
    x0 = setting.model.sample_initial(GAP_DRAWS, rng)
    low, high = np.asarray(first.u_low, float), np.asarray(first.u_high, float)
    half = GAP_DRAWS // 2
    u = np.concatenate([
        rng.uniform(low, high, (half, first.horizon, first.nu)),
        np.clip(setting.u_init + np.asarray(setting.exploration_std, float)
                * rng.standard_normal((GAP_DRAWS - half, first.horizon, first.nu)), low, high)])
    out = []
    for model, users in needs.items():
        gap = max((check_optional_model(p, model, x0, u, rng, f"problem {experiment.problem}")
                   for p in ((first,) if later is first else (first, later))),
                  key=lambda g: (g.disagreements, g.gap))
        if gap.approximate:
            print(f"problem {experiment.problem}: {gap.describe()} (used by "
                  f"{', '.join(users)})", file=sys.stderr, flush=True)
        out.append({"model": model, "controllers": users, **gap._asdict()})
    return out


def episode_log(out: Path, name: str, entry: Problem, identity: dict) -> StepLog | None:
    """The step log of an episode in progress, ``out/episodes/<name>/``, with the ``identity``
    of the episode (None for a problem whose episodes do not resume mid-way)."""
    return StepLog(out / "episodes" / name, identity=identity) if entry.resumable else None


def finished_episode(out: Path, name: str) -> None:
    """Remove the step log of an episode whose record is written (and ``episodes/`` once it is
    empty)."""
    shutil.rmtree(out / "episodes" / name, ignore_errors=True)
    try:
        (out / "episodes").rmdir()
    except OSError:          # absent, or other episodes in progress
        pass


def check_out_dir(path: Path, fingerprint: dict, what: str) -> None:
    """``path`` (a JSON file) holds ``fingerprint`` (written if new); another one is a one-line
    error: the folder belongs to another ``what``."""
    if path.exists():
        if read_json(path) != fingerprint:
            raise PPCInputError(f"--out {path.parent} holds {what} of a different problem or "
                                "configuration; choose another folder or remove it")
    else:
        write_json_atomic(path, fingerprint)


def run_seed(experiment: Experiment, controller: str, units: int | None, seed: int,
             out: Path) -> dict:
    """One seed's record (run in a worker), its episode logged step by step where it resumes."""
    identity = {"experiment": experiment.fingerprint(), "controller": controller, "units": units}
    log = episode_log(out, f"seed-{seed}", experiment.entry, identity)
    record = experiment.episode(controller, units, seed, log=log)
    return {"controller": controller, "units": units, **record}


def run_experiment(experiment: Experiment, controller: str, units: int | None,
                   seeds: list[int], out: str | Path, *, workers: int = 1,
                   progress: bool = True) -> dict:
    """Run (or resume) ``controller`` on ``seeds`` into ``out`` (module docstring); returns the
    summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entry = experiment.entry
    check_out_dir(out / "experiment.json",
                  {**experiment.fingerprint(), "controller": controller, "units": units},
                  "an experiment")
    log = JsonLines(out / "runs.jsonl")
    records = [r for r in log.read() if r.get("seed") in seeds]
    done = {r["seed"] for r in records}
    todo = [s for s in seeds if s not in done]
    label = f"run[{entry.name}:{controller}]"
    summary = _write_summary(experiment, controller, units, records, out)
    if todo:
        if progress:
            print(f"{label}: {len(todo)} episodes to run ({len(done)} done); loading the kernels "
                  "(compiled on a first run) ...", file=sys.stderr, flush=True)
        tasks = [(run_seed, (experiment, controller, units, s, out)) for s in todo]
        with Progress(len(seeds), label, enabled=progress, initial=len(done)) as bar:
            for record in run_all(tasks, workers):
                log.append(record)
                records.append(record)
                finished_episode(out, f"seed-{record['seed']}")
                summary = _write_summary(experiment, controller, units, records, out)
                bar.update(1, f"seed {record['seed']}: {record['status']}")
    if entry.figure is not None and records:
        entry.figure(experiment.config, sorted(records, key=lambda r: r["seed"]),
                     out / "episodes.png")
    return summary


def _write_summary(experiment: Experiment, controller: str, units, records: list[dict],
                   out: Path) -> dict:
    entry = experiment.entry
    ordered = sorted(records, key=lambda r: r["seed"])
    summary = {"problem": entry.name, "controller": controller, "units": units,
               "seeds": [r["seed"] for r in ordered], **summarise(ordered, entry.metrics)}
    write_json_atomic(out / "summary.json", summary)
    return summary
