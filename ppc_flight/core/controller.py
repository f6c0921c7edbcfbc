"""Controllers of the closed loop, and the receding-horizon particle predictive controller
(paper Sections 1, 3 and 5).

A :class:`Controller` turns observations into controls, one control instant at a time, and keeps
nothing on itself: every call returns a record (:class:`Decision`) that the next call takes back::

    step = controller.start(y0, rng)            # k = 0
    step = controller.step(step, y_k, rng)      # k >= 1; apply step.u to the plant

A :class:`ResumableController` can also rebuild a step an earlier run took (:class:`TakenStep`,
read back from its log) without planning it again: :meth:`~ResumableController.replay` brings the
controller's own state forward exactly as the original step did, so that the loop resumes
bit-identically (:mod:`ppc_flight.core.loop`).  Exactness needs per-step random streams: the
original step k drew its filter update first from its own stream k, and so does the replay.

:class:`RecedingHorizonController` is the one controller of the harness.  At every control
instant k: observe ``y_k`` -> particle-filter update (paper Section 2) -> plan the horizon from a
warm start with its :class:`~ppc_flight.core.planner.Planner` -> apply ``u*[0]``.  With the SAME
planner (:meth:`RecedingHorizonController.ppc`) it is PPC (Algorithms 1-3); with a baseline's
planner (MPPI, CEM, NMPC) it is that baseline on PPC's own filter, warm starts and replay: only
the planner differs.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np

from ppc_flight.core.filter import FilterState, ParticleFilter, PriorMixture
from ppc_flight.core.planner import Budget, Plan, Planner, ReplicateHook, Replicates
from ppc_flight.core.same import SamePlanner
from ppc_flight.core.setting import Setting
from ppc_flight.core.warmstart import WARM_STARTS


@runtime_checkable
class Decision(Protocol):
    """What a controller returns at control instant ``k``: the control ``u`` ``(nu,)`` to apply,
    the wall time ``wall_s`` it took, and ``diagnostics`` (controller-specific)."""

    k: int
    u: np.ndarray
    wall_s: float
    diagnostics: Any


@runtime_checkable
class Controller(Protocol):
    """Observations in, controls out; all state travels in the returned :class:`Decision`."""

    def start(self, y0: np.ndarray, rng: np.random.Generator) -> Decision:
        """The first control instant (k = 0) from the first observation ``y0``."""

    def step(self, previous: Decision, y: np.ndarray, rng: np.random.Generator) -> Decision:
        """Control instant ``previous.k + 1``, after ``previous.u`` was applied and ``y`` observed."""

    def warm_up(self, y0: np.ndarray) -> None:
        """Compile whatever the first call would compile (no effect on any result)."""


@dataclass(frozen=True)
class TakenStep:
    """A control step an earlier run took: its observation ``y`` ``(ny,)``, the applied control
    ``u`` ``(nu,)``, the full plan ``plan`` ``(N, nu)`` (the next warm start), the wall time
    ``wall_s`` it took then, the planner's ``evaluations`` (rollouts of one replicate) and
    ``work`` (:attr:`~ppc_flight.core.planner.Plan.work`), the process CPU time ``cpu_s`` and the
    load average ``load`` at its end (:class:`ControlStep`)."""

    y: np.ndarray
    u: np.ndarray
    plan: np.ndarray
    wall_s: float
    evaluations: int = 0
    work: tuple[int, ...] = ()
    cpu_s: float = 0.0
    load: float = 0.0


@runtime_checkable
class ResumableController(Controller, Protocol):
    """A :class:`Controller` that can replay the steps an earlier run took."""

    def replay(self, previous: Decision | None, y: np.ndarray, taken: TakenStep,
               rng: np.random.Generator) -> Decision:
        """Step ``taken`` (k = 0 when ``previous`` is None), not planned again: the controller's
        state carried forward from ``previous`` and ``y`` as the original step did (drawing the
        same numbers first from ``rng``, the step's own stream), the control and plan ``taken``."""


@dataclass(frozen=True)
class ControlStep:
    """One control instant: ``k``, the control to apply ``u`` ``(nu,)``, the planner's ``plan``
    (:class:`~ppc_flight.core.planner.Plan`: ``plan.u`` ``(N, nu)`` warm-starts the next horizon,
    ``plan.info`` its diagnostics), the filter ``posterior`` at k, the wall time of filtering +
    planning ``wall_s``, the process CPU time it took ``cpu_s`` (all threads; s) and the one-minute
    load average of the machine at its end ``load`` (what else ran beside it).  A replayed step
    (:meth:`RecedingHorizonController.replay`) has only ``plan.u``, ``plan.evaluations`` and
    ``plan.work`` (``plan.info`` None)."""

    k: int
    u: np.ndarray
    plan: Plan
    posterior: FilterState
    wall_s: float
    cpu_s: float = 0.0
    load: float = 0.0

    @property
    def diagnostics(self) -> Any:
        """The planner's diagnostics of this step (``plan.info``)."""
        return self.plan.info


#: ``budget_at(k, t0) -> Budget | None``: the budget of control step ``k``, which began at the
#: ``time.perf_counter()`` instant ``t0`` (None: the planner's configured work)
BudgetHook = Callable[[int, float], "Budget | None"]


def deadlines(first_s: float, later_s: float) -> BudgetHook:
    """Wall-clock budgets per control step: ``first_s`` for the first (k = 0), ``later_s`` for
    every later one, counted from the step's start (the filter update included).

    >>> deadlines(2.0, 0.5)(3, 10.0)
    Budget(deadline=10.5, work=None)
    """
    return lambda k, t0: Budget(deadline=t0 + (first_s if k == 0 else later_s))


def logged_work(work: list[tuple[int, ...]]) -> BudgetHook:
    """The work each step of a logged episode did (``work[k]``), to redo exactly: an episode
    planned against deadlines, run again bit for bit."""
    return lambda k, t0: Budget(work=tuple(work[k]))


def _load() -> float:
    """The one-minute load average (0 where the system has none)."""
    try:
        return float(os.getloadavg()[0])
    except OSError:
        return 0.0


class RecedingHorizonController:
    """Particle filter + a planner with warm starts: PPC with SAME, a baseline with its planner.

    ``planners`` is one :class:`~ppc_flight.core.planner.Planner` or a pair (first horizon, later
    horizons), e.g. SAME with the long first schedule and the short later one.
    ``replicates(previous, posterior, u_prev, y)`` gives the planner's replicate distributions at
    control instant k (:data:`~ppc_flight.core.planner.ReplicateHook`); the default is the
    posterior itself and the filter's mixture (12) (the prior at k = 0), which ignores ``y``; a
    problem whose states are partly observed exactly fills them in from ``y``
    (:class:`ppc_flight.terrain_following.filter.ReplicateSource`).  ``warm_start`` maps the
    previous plan ``(N, nu)`` to the next initial trajectory (:mod:`ppc_flight.core.warmstart`);
    ``u_init`` ``(N, nu)`` starts the first horizon.  :meth:`for_setting` builds it from a
    :class:`~ppc_flight.core.setting.Setting`, :meth:`ppc` builds PPC.
    """

    def __init__(self, particle_filter: ParticleFilter, planners: Planner | tuple[Planner, Planner],
                 warm_start: Callable[[np.ndarray], np.ndarray], u_init: np.ndarray, *,
                 replicates: ReplicateHook | None = None, budgets: BudgetHook | None = None):
        self.filter = particle_filter
        self.first_planner, self.later_planner = (planners if isinstance(planners, tuple)
                                                  else (planners, planners))
        self.warm_start = warm_start
        self.u_init = np.asarray(u_init, dtype=np.float64)
        self.hook = replicates
        self.budgets = budgets

    def with_budgets(self, budgets: BudgetHook | None) -> "RecedingHorizonController":
        """The same controller planning each step within ``budgets(k, t0)`` (:func:`deadlines`,
        :func:`logged_work`; None: the planners' configured work).  A budget needs planners that
        plan against one (``anytime``): a one-line error names a planner that does not."""
        from ppc_flight.errors import PPCInputError

        if budgets is not None:
            for planner in (self.first_planner, self.later_planner):
                if not getattr(planner, "anytime", False):
                    raise PPCInputError(f"{type(planner).__name__} does not plan against a "
                                        "deadline (no anytime = True): use fixed units")
        return RecedingHorizonController(self.filter, (self.first_planner, self.later_planner),
                                         self.warm_start, self.u_init, replicates=self.hook,
                                         budgets=budgets)

    def _plan(self, planner: Planner, k: int, t0: float, u_init: np.ndarray,
              replicates: Replicates, y: np.ndarray, rng: np.random.Generator) -> Plan:
        budget = self.budgets(k, t0) if self.budgets is not None else None
        if budget is None:
            return planner.plan(u_init, replicates, y, rng)
        return planner.plan(u_init, replicates, y, rng, budget)

    @classmethod
    def for_setting(cls, setting: Setting, planners: Planner | tuple[Planner, Planner]
                    ) -> "RecedingHorizonController":
        """``planners`` on the filter of ``setting`` (:meth:`Setting.particle_filter`), warm-started
        as ``setting.planner.warm_start`` says, from ``setting.u_init``, with the setting's
        replicate hook."""
        return cls(setting.particle_filter(), planners, WARM_STARTS[setting.planner.warm_start],
                   setting.u_init, replicates=setting.replicates)

    @classmethod
    def ppc(cls, setting: Setting, evaluators) -> "RecedingHorizonController":
        """PPC on ``setting``: SAME planners of ``setting.planner`` (``same`` and the first
        schedule on the first horizon, ``later_same`` and the later schedule after it) over the
        setting's horizon problems.  ``evaluators`` run the replicate rewards: one, or a pair
        (first horizon's, later horizons'), e.g. ``setting.planner.open_evaluators(
        setting.problems, stack)``."""
        config, (first, later) = setting.planner, setting.problems
        evaluators = evaluators if isinstance(evaluators, tuple) else (evaluators, evaluators)
        planners = (SamePlanner(first, setting.model, config.same, evaluators[0],
                                config.rho_first()),
                    SamePlanner(later, setting.model, config.later_same, evaluators[1],
                                config.rho_later()))
        return cls.for_setting(setting, planners)

    def replicates_at(self, previous: FilterState | None, posterior: FilterState,
                      u_prev: np.ndarray | None, y: np.ndarray) -> Replicates:
        """The replicate distributions at control instant k (the hook's, or the filter's own)."""
        if self.hook is not None:
            return Replicates(*self.hook(previous, posterior, u_prev, y))
        if previous is None:
            return Replicates(posterior, PriorMixture(self.filter.model))
        return Replicates(posterior, self.filter.predictive(previous, u_prev))

    def start(self, y0: np.ndarray, rng: np.random.Generator) -> ControlStep:
        """k = 0: filter from the prior, plan the first horizon from ``u_init``."""
        t0, c0 = time.perf_counter(), time.process_time()
        posterior = self.filter.initialise(y0, rng)
        plan = self._plan(self.first_planner, 0, t0, self.u_init,
                          self.replicates_at(None, posterior, None, y0), y0, rng)
        return ControlStep(0, plan.u[0].copy(), plan, posterior, time.perf_counter() - t0,
                           time.process_time() - c0, _load())

    def step(self, previous: ControlStep, y: np.ndarray, rng: np.random.Generator) -> ControlStep:
        """k >= 1: filter update with the applied ``previous.u`` and ``y_k``; warm-started plan."""
        t0, c0 = time.perf_counter(), time.process_time()
        k = previous.k + 1
        posterior = self.filter.update(previous.posterior, previous.u, y, rng)
        replicates = self.replicates_at(previous.posterior, posterior, previous.u, y)
        plan = self._plan(self.later_planner, k, t0, self.warm_start(previous.plan.u), replicates,
                          y, rng)
        return ControlStep(k, plan.u[0].copy(), plan, posterior, time.perf_counter() - t0,
                           time.process_time() - c0, _load())

    def replay(self, previous: ControlStep | None, y: np.ndarray, taken: TakenStep,
               rng: np.random.Generator) -> ControlStep:
        """A step already taken: the filter initialised (k = 0) or updated with ``previous.u`` and
        ``y`` -- the first draws of ``rng``, as in :meth:`start` / :meth:`step` -- and the logged
        control and plan; no planning.  Its ``wall_s``, ``cpu_s``, ``load``, ``plan.evaluations``
        and ``plan.work`` are the original step's."""
        if previous is None:
            k, posterior = 0, self.filter.initialise(y, rng)
        else:
            k, posterior = previous.k + 1, self.filter.update(previous.posterior, previous.u, y, rng)
        plan = Plan(np.array(taken.plan, dtype=np.float64), evaluations=int(taken.evaluations),
                    work=tuple(taken.work))
        return ControlStep(k, np.array(taken.u, dtype=np.float64), plan, posterior,
                           float(taken.wall_s), float(taken.cpu_s), float(taken.load))

    def warm_up(self, y0: np.ndarray) -> None:
        """One filter step and each planner's warm-up on a private random stream: compiles the
        kernels (the SAME block runner is compiled once per process) so that the timed first
        horizon does not include compilation.  Changes no later result: the private stream is
        discarded, and a problem's evaluation memo only returns exact values."""
        rng = np.random.default_rng(0)
        posterior = self.filter.initialise(y0, rng)
        self.filter.update(posterior, self.u_init[0], y0, rng)
        replicates = self.replicates_at(None, posterior, None, y0)
        for planner in (self.first_planner, self.later_planner):
            planner.warm_up(self.u_init, replicates, y0, rng)
