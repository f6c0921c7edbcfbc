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

:class:`RecedingHorizonController` is PPC.  At every control instant k: observe ``y_k`` ->
particle-filter update (paper Section 2) -> plan the horizon with SAME (Algorithms 1-3) from a
warm start -> apply ``u*[0]``.  Other controllers (the MPPI / CEM / NMPC baselines) implement the
same protocol and plug into the same loop (:func:`ppc_flight.core.loop.run_closed_loop`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np

from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.filter import FilterState, ParticleFilter, PriorMixture, Proposal
from ppc_flight.core.model import HorizonProblem, StateSpaceModel
from ppc_flight.core.same import ChainState, SameDiagnostics, SamePlanner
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
    ``u`` ``(nu,)``, the full plan ``plan`` ``(N, nu)`` (the next warm start) and the wall time
    ``wall_s`` it took then."""

    y: np.ndarray
    u: np.ndarray
    plan: np.ndarray
    wall_s: float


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
    """One control instant of PPC: ``k``, the control to apply ``u`` ``(nu,)``, the planned
    trajectory ``plan`` (its ``u`` is ``(N, nu)``), the planner's ``diagnostics``, the filter
    ``posterior`` at k and the wall time of filtering + planning ``wall_s``.  A replayed step
    (:meth:`RecedingHorizonController.replay`) has only ``plan.u`` (no replicates) and
    ``diagnostics`` None."""

    k: int
    u: np.ndarray
    plan: ChainState
    diagnostics: SameDiagnostics
    posterior: FilterState
    wall_s: float


def particle_filter_for(config: PlannerConfig, model: StateSpaceModel, *,
                        proposal: Proposal | None = None,
                        wrap_filter: Callable[[ParticleFilter], Any] | None = None):
    """The particle filter of ``config`` (particles, resampling) over ``model`` with the importance
    density ``proposal`` (default: bootstrap), wrapped by ``wrap_filter`` if given: the filter PPC
    and every baseline controller run."""
    pf = ParticleFilter(model, config.particles, resampling=config.resampling, proposal=proposal)
    return pf if wrap_filter is None else wrap_filter(pf)


#: ``replicates(previous, posterior, u_prev, y) -> (posterior to start from, sampler of (12))``
ReplicateHook = Callable[[FilterState | None, FilterState, np.ndarray | None, np.ndarray],
                         tuple[FilterState, Any]]

#: iterations of the compile-only planning call of :meth:`RecedingHorizonController.warm_up`
_WARM_UP_ITERATIONS = 2


class RecedingHorizonController:
    """PPC: particle filter + SAME planner with warm starts.

    ``planners`` is one :class:`SamePlanner` or a pair (first horizon, later horizons), e.g. with a
    more exploratory sampler for the long first horizon.  ``replicates(previous, posterior,
    u_prev, y)`` gives the planner's replicate distributions at control instant k: the filter
    posterior the replicates start from and the sampler of the proposal (12) of Algorithm 2
    (``previous`` and ``u_prev`` are ``None`` at k = 0).  The default is the posterior itself and
    the filter's mixture (the prior at k = 0), which ignores ``y``; a problem whose states are
    partly observed exactly fills them in from ``y``, and one that plans with the posterior mean
    of some states sets them (:class:`ppc_flight.terrain_following.filter.ReplicateSource`).
    ``first_rho`` / ``later_rho`` are the annealing schedules (as ``(L,)`` rho arrays) of the first
    and the later horizons; ``warm_start`` maps the previous plan ``(N, nu)`` to the next initial
    trajectory (:mod:`ppc_flight.core.warmstart`); ``u_init`` ``(N, nu)`` starts the first horizon.
    :meth:`from_config` builds it from a :class:`~ppc_flight.core.config.PlannerConfig`.
    """

    def __init__(self, particle_filter: ParticleFilter,
                 planners: SamePlanner | tuple[SamePlanner, SamePlanner],
                 first_rho: np.ndarray, later_rho: np.ndarray,
                 warm_start: Callable[[np.ndarray], np.ndarray], u_init: np.ndarray, *,
                 replicates: ReplicateHook | None = None):
        self.filter = particle_filter
        self.first_planner, self.later_planner = (planners if isinstance(planners, tuple)
                                                  else (planners, planners))
        self.first_rho = np.asarray(first_rho, dtype=np.int64)
        self.later_rho = np.asarray(later_rho, dtype=np.int64)
        self.warm_start = warm_start
        self.u_init = np.asarray(u_init, dtype=np.float64)
        self.replicates = replicates or self._filter_replicates

    def _filter_replicates(self, previous, posterior, u_prev, y):
        """The default replicate distributions: the posterior and the filter's mixture (12)."""
        if previous is None:
            return posterior, PriorMixture(self.filter.model)
        return posterior, self.filter.predictive(previous, u_prev)

    @classmethod
    def from_config(cls, config: PlannerConfig, model: StateSpaceModel,
                    problem: HorizonProblem | tuple[HorizonProblem, HorizonProblem],
                    evaluator, u_init: np.ndarray, *, proposal: Proposal | None = None,
                    replicates: ReplicateHook | None = None,
                    wrap_filter: Callable[[ParticleFilter], Any] | None = None
                    ) -> "RecedingHorizonController":
        """PPC over ``model`` (filter) and ``problem`` (planner) with the settings of ``config``;
        ``evaluator`` runs the replicate rewards (``config.make_evaluator(problem)``), ``proposal``
        is the filter's importance density (default: bootstrap); ``wrap_filter`` turns the particle
        filter into the one the controller runs (same ``initialise``/``update``/``predictive``/
        ``model``; e.g. one that also estimates parameters marginally).  ``problem`` and
        ``evaluator`` may each be a pair (first horizon, later horizons), for a problem whose
        later horizons plan with another reward (e.g. a sharper one)."""
        pf = particle_filter_for(config, model, proposal=proposal, wrap_filter=wrap_filter)
        problems = problem if isinstance(problem, tuple) else (problem, problem)
        evaluators = evaluator if isinstance(evaluator, tuple) else (evaluator, evaluator)
        planners = (SamePlanner(problems[0], model, config.same, evaluators[0]),
                    SamePlanner(problems[1], model, config.later_same, evaluators[1]))
        return cls(pf, planners, config.rho_first(), config.rho_later(),
                   WARM_STARTS[config.warm_start], u_init, replicates=replicates)

    def start(self, y0: np.ndarray, rng: np.random.Generator) -> ControlStep:
        """k = 0: filter from the prior, plan the first horizon (the long one)."""
        t0 = time.perf_counter()
        posterior = self.filter.initialise(y0, rng)
        start, predictive = self.replicates(None, posterior, None, y0)
        plan, diag = self.first_planner.plan(self.u_init, y0, predictive, start, self.first_rho, rng)
        return ControlStep(0, plan.u[0].copy(), plan, diag, posterior, time.perf_counter() - t0)

    def step(self, previous: ControlStep, y: np.ndarray, rng: np.random.Generator) -> ControlStep:
        """k >= 1: filter update with the applied ``previous.u`` and ``y_k``; warm-started plan."""
        t0 = time.perf_counter()
        posterior = self.filter.update(previous.posterior, previous.u, y, rng)
        start, predictive = self.replicates(previous.posterior, posterior, previous.u, y)
        u_init = self.warm_start(previous.plan.u)
        plan, diag = self.later_planner.plan(u_init, y, predictive, start, self.later_rho, rng)
        return ControlStep(previous.k + 1, plan.u[0].copy(), plan, diag, posterior,
                           time.perf_counter() - t0)

    def replay(self, previous: ControlStep | None, y: np.ndarray, taken: TakenStep,
               rng: np.random.Generator) -> ControlStep:
        """A step already taken: the filter initialised (k = 0) or updated with ``previous.u`` and
        ``y`` -- the first draws of ``rng``, as in :meth:`start` / :meth:`step` -- and the logged
        control and plan; no planning.  Its ``wall_s`` is the original step's."""
        if previous is None:
            k, posterior = 0, self.filter.initialise(y, rng)
        else:
            k, posterior = previous.k + 1, self.filter.update(previous.posterior, previous.u, y, rng)
        plan_u = np.array(taken.plan, dtype=np.float64)
        empty = np.empty(0)
        plan = ChainState(plan_u, empty, empty, empty, empty)
        return ControlStep(k, np.array(taken.u, dtype=np.float64), plan, None, posterior,
                           float(taken.wall_s))

    def warm_up(self, y0: np.ndarray) -> None:
        """One filter step and a two-iteration plan of each planner on a private random stream:
        compiles the kernels (the SAME block runner is compiled once per process) so that the
        timed first horizon does not include compilation.  Changes no later result: the private
        stream is discarded, and a problem's evaluation memo only returns exact values."""
        rng = np.random.default_rng(0)
        posterior = self.filter.initialise(y0, rng)
        self.filter.update(posterior, self.u_init[0], y0, rng)
        start, predictive = self.replicates(None, posterior, None, y0)
        for planner, rho in ((self.first_planner, self.first_rho),
                             (self.later_planner, self.later_rho)):
            planner.plan(self.u_init, y0, predictive, start, rho[:_WARM_UP_ITERATIONS], rng)
