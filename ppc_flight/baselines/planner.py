"""The planner interface of the baselines, and the controller that runs a planner on PPC's filter.

A :class:`Planner` maps a warm-start control trajectory and the filter posterior to a plan::

    result = planner.plan(u_init (N, nu), posterior, y (ny,), rng)   # -> PlanResult
    result.u (N, nu); result.evaluations (horizon rollouts used); result.diagnostics (dict)

and keeps nothing on itself between calls (STYLE 3).  What every baseline planner optimises is
the problem's own expected horizon reward, estimated on ``R`` replicates ``c_r = (x0_r, v_r)``
drawn from the posterior (``x0``) and the problem's disturbance sampler (``v``)::

    J(u) = -log (1/R) sum_r r(c_r, u) = -log mean_r exp(log r(c_r, u))          (paper (10)-(11))

with ``log r`` the problem's njit kernel (:func:`ppc_flight.core.model.log_reward`): the quantity
whose marginal maximiser (14) SAME samples for.  One draw of replicates per plan is shared by all
candidate trajectories (common random numbers), so candidates are ranked on identical draws.  A
state constraint handled by rejection makes ``log r = -inf`` for the replicates that leave the box;
``J`` is ``+inf`` only when all of them do.

:class:`PlannerController` is the :class:`~ppc_flight.core.controller.Controller` of a baseline.
**What a baseline sees** is exactly what PPC sees: the same observations ``y_k`` and the *same*
particle filter (the problem's model, particle count, resampling scheme and importance proposal,
and the problem's replicate hook -- e.g. the F-16's, which fills in the exactly observed states
from ``y``), built as :meth:`RecedingHorizonController.from_config` builds it.  Only the planner
differs, so a comparison isolates the planner.  Warm starts are PPC's (``planner.warm_start``:
shift by one, append zero / repeat the last control).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np

from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.controller import ReplicateHook, particle_filter_for
from ppc_flight.core.filter import FilterState, ParticleFilter, Proposal
from ppc_flight.core.model import HorizonProblem, StateSpaceModel
from ppc_flight.core.warmstart import WARM_STARTS


@dataclass(frozen=True)
class PlanResult:
    """A plan: the control trajectory ``u`` ``(N, nu)``, the number of horizon rollouts
    (``log r`` evaluations of one replicate) it used, and planner-specific ``diagnostics``."""

    u: np.ndarray
    evaluations: int
    diagnostics: dict = field(default_factory=dict)


@runtime_checkable
class Planner(Protocol):
    """A planner of one horizon on the filter posterior."""

    def plan(self, u_init: np.ndarray, posterior: FilterState, y: np.ndarray,
             rng: np.random.Generator) -> PlanResult:
        """Plan from the warm start ``u_init`` ``(N, nu)`` on ``posterior`` (the replicates'
        initial states) after observing ``y``."""


def control_box(problem: HorizonProblem) -> tuple[np.ndarray, np.ndarray]:
    """The problem's control box ``(u_low, u_high)``, each ``(nu,)`` float64."""
    return (np.asarray(problem.u_low, dtype=np.float64),
            np.asarray(problem.u_high, dtype=np.float64))


def per_component(values, nu: int) -> np.ndarray:
    """One value for all ``nu`` control components, or one each: ``(nu,)``."""
    return np.broadcast_to(np.asarray(values, dtype=np.float64), (nu,)).copy()


class SamplingPlanner:
    """What the sampling planners (MPPI, CEM) share: ``problem``, ``config``, the exploration std
    ``scale`` ``(nu,)`` (the config field named by ``scale_field``) and the control box."""

    scale_field = "sigma"

    def __init__(self, problem: HorizonProblem, config: Any):
        self.problem, self.config = problem, config
        self.scale = per_component(getattr(config, self.scale_field), problem.nu)
        self.low, self.high = control_box(problem)

    def clipped(self, u: np.ndarray) -> np.ndarray:
        """``u`` clipped to the control box (float64)."""
        return np.clip(np.asarray(u, dtype=np.float64), self.low, self.high)


def draw_initial_states(posterior: FilterState, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` initial states ``(n, nx)`` drawn from the weighted particles (multinomial)."""
    idx = rng.choice(posterior.weights.shape[0], size=n, p=posterior.weights)
    return posterior.particles[idx]


class ExpectedCost:
    """``J(u)`` (module docstring) of many candidate trajectories on one draw of ``R`` replicates.

    ``x0`` ``(R, nx)``, ``v`` ``(R, N, nv)``; :meth:`__call__` takes ``u`` ``(K, N, nu)`` and returns
    ``(K,)`` costs (a Python loop over candidates, each one batched kernel call over the R
    replicates).
    """

    def __init__(self, problem: HorizonProblem, x0: np.ndarray, v: np.ndarray):
        self.problem = problem
        self.x0 = np.ascontiguousarray(x0, dtype=np.float64)
        self.v = np.ascontiguousarray(v, dtype=np.float64)
        self.memo = problem.new_memo()
        self.evaluations = 0

    @classmethod
    def draw(cls, problem: HorizonProblem, posterior: FilterState, replicates: int,
             rng: np.random.Generator) -> "ExpectedCost":
        """Replicates drawn from ``posterior`` (x0) and ``problem.sample_disturbances`` (v)."""
        x0 = draw_initial_states(posterior, replicates, rng)
        return cls(problem, x0, problem.sample_disturbances(replicates, rng))

    def __call__(self, u: np.ndarray) -> np.ndarray:
        u = np.ascontiguousarray(u, dtype=np.float64)
        n_rep = self.x0.shape[0]
        log_r = np.empty((u.shape[0], n_rep))
        kernel, params = self.problem.kernel, self.problem.params
        for k in range(u.shape[0]):
            kernel(self.x0, self.v, u[k], params, self.memo, log_r[k])
        self.evaluations += u.shape[0] * n_rep
        return -log_mean_exp(log_r)


def log_mean_exp(a: np.ndarray) -> np.ndarray:
    """``log mean_r exp(a[k, r])`` over the last axis, ``-inf`` where every entry is."""
    top = a.max(axis=1)
    safe = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        return safe + np.log(np.exp(a - safe[:, None]).mean(axis=1))


@dataclass(frozen=True)
class PlannerStep:
    """One control instant of a :class:`PlannerController`: ``k``, the control ``u`` ``(nu,)``, the
    plan ``plan_u`` ``(N, nu)`` (the next warm start), the planner's ``diagnostics`` (its
    :class:`PlanResult`), the filter ``posterior`` and the wall time ``wall_s`` (filter + plan)."""

    k: int
    u: np.ndarray
    plan_u: np.ndarray
    diagnostics: PlanResult
    posterior: FilterState
    wall_s: float


class PlannerController:
    """PPC's particle filter + any :class:`Planner`: a :class:`~ppc_flight.core.controller.Controller`.

    ``planners`` is one planner or a pair (first horizon, later horizons); ``replicates`` is the
    problem's replicate hook (:data:`~ppc_flight.core.controller.ReplicateHook`; only its posterior
    is used: the baselines draw ``x0`` from it), ``warm_start`` maps a plan to the next initial
    trajectory, ``u_init`` ``(N, nu)`` starts the first horizon.  :meth:`from_config` builds the
    filter exactly as :meth:`RecedingHorizonController.from_config` does.
    """

    def __init__(self, particle_filter: ParticleFilter, planners: Planner | tuple[Planner, Planner],
                 warm_start: Callable[[np.ndarray], np.ndarray], u_init: np.ndarray, *,
                 replicates: ReplicateHook | None = None):
        self.filter = particle_filter
        self.first_planner, self.later_planner = (planners if isinstance(planners, tuple)
                                                  else (planners, planners))
        self.warm_start = warm_start
        self.u_init = np.asarray(u_init, dtype=np.float64)
        self.replicates = replicates

    @classmethod
    def from_config(cls, config: PlannerConfig, model: StateSpaceModel,
                    planners: Planner | tuple[Planner, Planner], u_init: np.ndarray, *,
                    proposal: Proposal | None = None, replicates: ReplicateHook | None = None,
                    wrap_filter: Callable[[ParticleFilter], Any] | None = None
                    ) -> "PlannerController":
        """The filter of ``config`` over ``model`` (``proposal``, ``wrap_filter`` as for PPC) and
        ``planners``, warm-started as ``config.warm_start`` says."""
        pf = particle_filter_for(config, model, proposal=proposal, wrap_filter=wrap_filter)
        return cls(pf, planners, WARM_STARTS[config.warm_start], u_init, replicates=replicates)

    def _start_posterior(self, previous, posterior, u_prev, y) -> FilterState:
        if self.replicates is None:
            return posterior
        return self.replicates(previous, posterior, u_prev, y)[0]

    def start(self, y0: np.ndarray, rng: np.random.Generator) -> PlannerStep:
        """k = 0: filter from the prior, plan the first horizon from ``u_init``."""
        t0 = time.perf_counter()
        posterior = self.filter.initialise(y0, rng)
        start = self._start_posterior(None, posterior, None, y0)
        result = self.first_planner.plan(self.u_init, start, y0, rng)
        return PlannerStep(0, result.u[0].copy(), result.u, result, posterior,
                           time.perf_counter() - t0)

    def step(self, previous: PlannerStep, y: np.ndarray, rng: np.random.Generator) -> PlannerStep:
        """k >= 1: filter update with ``previous.u`` and ``y``; plan from the shifted plan."""
        t0 = time.perf_counter()
        posterior = self.filter.update(previous.posterior, previous.u, y, rng)
        start = self._start_posterior(previous.posterior, posterior, previous.u, y)
        result = self.later_planner.plan(self.warm_start(previous.plan_u), start, y, rng)
        return PlannerStep(previous.k + 1, result.u[0].copy(), result.u, result, posterior,
                           time.perf_counter() - t0)

    def warm_up(self, y0: np.ndarray) -> None:
        """One filter step and one plan of each planner on a private stream (compiles kernels)."""
        rng = np.random.default_rng(0)
        posterior = self.filter.initialise(y0, rng)
        self.filter.update(posterior, self.u_init[0], y0, rng)
        start = self._start_posterior(None, posterior, None, y0)
        for planner in (self.first_planner, self.later_planner):
            planner.plan(self.u_init, start, y0, rng)
