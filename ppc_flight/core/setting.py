"""A :class:`Setting`: one problem as every controller sees it.

It holds what a receding-horizon controller is built from -- the filter's model and importance
proposal, the horizon problem(s) the planner solves, the shared planner settings, the first
horizon's start, the problem's replicate hook and filter wrapper -- and the exploration scale the
sampling baselines start from.  PPC and every baseline are built from the same Setting
(:meth:`~ppc_flight.core.controller.RecedingHorizonController.for_setting`), so a comparison
isolates the planner: the same observations, the same particle filter, the same warm starts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.filter import ParticleFilter, Proposal
from ppc_flight.core.model import HorizonProblem, StateSpaceModel, check_problem
from ppc_flight.core.planner import ReplicateHook


@dataclass(frozen=True)
class Setting:
    """One problem as every controller sees it (module docstring).

    ``model`` the filter's :class:`~ppc_flight.core.model.StateSpaceModel`; ``problem`` the first
    horizon's :class:`~ppc_flight.core.model.HorizonProblem` and ``later_problem`` the later
    horizons' where it differs (e.g. a sharper reward); ``planner`` the shared
    :class:`~ppc_flight.core.config.PlannerConfig` (filter size, resampling, warm start, and SAME's
    settings); ``u_init`` ``(N, nu)`` the first horizon's start; ``exploration_std`` ``(nu,)`` the
    baselines' exploration std (MPPI's sigma, CEM's initial spread); ``proposal`` the filter's
    importance density (None: bootstrap); ``replicates`` the problem's replicate hook
    (:data:`~ppc_flight.core.planner.ReplicateHook`; None: the filter's own posterior and
    mixture (12)); ``wrap_filter`` turns the particle filter into the one the controller runs
    (the same ``initialise`` / ``update`` / ``predictive`` / ``model``; None: as it is).  The
    horizon problems are checked against the kernel contract on construction
    (:func:`~ppc_flight.core.model.check_problem`).
    """

    model: StateSpaceModel
    problem: HorizonProblem
    planner: PlannerConfig
    u_init: np.ndarray
    exploration_std: tuple[float, ...]
    proposal: Proposal | None = None
    replicates: ReplicateHook | None = None
    wrap_filter: Callable[[ParticleFilter], Any] | None = None
    later_problem: HorizonProblem | None = None

    def __post_init__(self):
        first, later = self.problems
        check_problem(first)
        if later is not first:
            check_problem(later)

    @property
    def problems(self) -> tuple[HorizonProblem, HorizonProblem]:
        """(first horizon's problem, later horizons' problem)."""
        return self.problem, self.later_problem or self.problem

    def particle_filter(self):
        """The particle filter every controller of this setting runs: ``planner.particles``
        particles, ``planner.resampling``, the importance density ``proposal``, wrapped by
        ``wrap_filter``."""
        config = self.planner
        pf = ParticleFilter(self.model, config.particles, resampling=config.resampling,
                            proposal=self.proposal)
        return pf if self.wrap_filter is None else self.wrap_filter(pf)
