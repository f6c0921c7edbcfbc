"""The receding-horizon particle predictive controller (paper Sections 1, 3 and 5).

At every control instant k:  observe ``y_k`` -> particle-filter update -> plan the horizon with
SAME from a warm start -> apply ``u*[0]`` -> (the plant moves, the next observation arrives).

    ctrl = RecedingHorizonController(filter, (first_planner, later_planner), first_rho, later_rho,
                                     warm_start, u_init)
    step = ctrl.start(y0, rng)            # k = 0: filter initialised from p(x_0)
    while ...:
        plant.apply(step.u)
        step = ctrl.step(step, y, rng)    # k >= 1

The controller keeps no results on itself: every call returns a :class:`ControlStep` record.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ppc_flight.core.filter import FilterState, ParticleFilter, PriorMixture
from ppc_flight.core.same import ChainState, SameDiagnostics, SamePlanner


@dataclass(frozen=True)
class ControlStep:
    """One control instant: ``k``, the control to apply ``u`` ``(nu,)``, the planned trajectory
    ``plan`` (its ``u`` is ``(N, nu)``), the planner's ``diagnostics``, the filter ``posterior`` at k
    and the wall time of filtering + planning ``wall_s``."""

    k: int
    u: np.ndarray
    plan: ChainState
    diagnostics: SameDiagnostics
    posterior: FilterState
    wall_s: float


class RecedingHorizonController:
    """PPC: particle filter + SAME planner with warm starts.

    ``planners`` is one :class:`SamePlanner` or a pair (first horizon, later horizons), e.g. with a
    more exploratory sampler for the long first horizon.  ``predictive(previous_posterior, u_prev,
    y)`` builds the proposal (12) of Algorithm 2 at k >= 1; the default is the filter's mixture,
    which ignores ``y`` (a problem whose states are partly observed exactly fills them in from y).
    ``first_rho`` / ``later_rho`` are the annealing schedules (as ``(L,)`` rho arrays) of the first
    and the later horizons; ``warm_start`` maps the previous plan ``(N, nu)`` to the next initial
    trajectory (:mod:`ppc_flight.core.warmstart`); ``u_init`` ``(N, nu)`` starts the first horizon.
    """

    def __init__(self, particle_filter: ParticleFilter,
                 planners: SamePlanner | tuple[SamePlanner, SamePlanner],
                 first_rho: np.ndarray, later_rho: np.ndarray,
                 warm_start: Callable[[np.ndarray], np.ndarray], u_init: np.ndarray, *,
                 predictive: Callable[[FilterState, np.ndarray, np.ndarray], Any] | None = None):
        self.filter = particle_filter
        self.first_planner, self.later_planner = (planners if isinstance(planners, tuple)
                                                  else (planners, planners))
        self.first_rho = np.asarray(first_rho, dtype=np.int64)
        self.later_rho = np.asarray(later_rho, dtype=np.int64)
        self.warm_start = warm_start
        self.u_init = np.asarray(u_init, dtype=np.float64)
        self.predictive = predictive or (lambda state, u_prev, y: particle_filter.predictive(state, u_prev))

    def start(self, y0: np.ndarray, rng: np.random.Generator) -> ControlStep:
        """k = 0: filter from the prior, plan the first horizon (the long one)."""
        t0 = time.perf_counter()
        posterior = self.filter.initialise(y0, rng)
        predictive = PriorMixture(self.filter.model)
        plan, diag = self.first_planner.plan(self.u_init, y0, predictive, posterior, self.first_rho, rng)
        return ControlStep(0, plan.u[0].copy(), plan, diag, posterior, time.perf_counter() - t0)

    def step(self, previous: ControlStep, y: np.ndarray, rng: np.random.Generator) -> ControlStep:
        """k >= 1: filter update with the applied ``previous.u`` and ``y_k``; warm-started plan."""
        t0 = time.perf_counter()
        posterior = self.filter.update(previous.posterior, previous.u, y, rng)
        predictive = self.predictive(previous.posterior, previous.u, y)
        u_init = self.warm_start(previous.plan.u)
        plan, diag = self.later_planner.plan(u_init, y, predictive, posterior, self.later_rho, rng)
        return ControlStep(previous.k + 1, plan.u[0].copy(), plan, diag, posterior,
                           time.perf_counter() - t0)
