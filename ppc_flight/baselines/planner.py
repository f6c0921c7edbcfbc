"""The contract every baseline planner satisfies: one horizon plan from a warm start and the
filter's posterior.

A :class:`Planner` maps ``u_init`` ``(N, nu)`` (the warm start), the posterior
``FilterState`` (particles ``(I, nx)``, weights ``(I,)``), the current observation ``y`` and a
generator to a :class:`PlanResult`; the controller that wraps it owns the filter and the shift.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ppc_flight.core.filter import FilterState


@dataclass(frozen=True)
class PlanResult:
    """``u`` ``(N, nu)`` the plan; ``evaluations`` the work it took (e.g. IPOPT iterations or
    reward evaluations); ``diagnostics`` anything else worth recording."""

    u: np.ndarray
    evaluations: int
    diagnostics: dict


class Planner(Protocol):
    def plan(self, u_init: np.ndarray, posterior: FilterState, y: np.ndarray,
             rng: np.random.Generator) -> PlanResult:
        """One horizon plan ``(N, nu)`` warm started from ``u_init``."""
