"""The controllers of a comparison by name, and the knob that sizes each one to a compute budget.

A :class:`Setting` is what every controller of one problem is built from: the filter's model, the
planner's horizon problem, PPC's :class:`~ppc_flight.core.config.PlannerConfig` (filter size,
resampling, warm start; SAME's settings for the ``"ppc"`` row), the first horizon's start, the
problem's filter proposal / replicate hook / filter wrapper (as PPC gets them) and the baselines'
exploration scale.  :func:`build_controller` turns ``(name, setting, units)`` into a
:class:`~ppc_flight.core.controller.Controller`, where ``units`` is the controller's **knob**:

========  ==========================  =====================================================
name      knob (``units``)            what the first horizon gets
========  ==========================  =====================================================
ppc       SAME iterations, later      ``first_factor`` x the iterations (schedules scaled)
mppi      K samples per iteration     ``first_factor`` iterations (later: one)
cem       population per iteration   ``first_factor`` x the iterations
nmpc      IPOPT iterations per start  the same (``ppc_flight.baselines.nmpc``, car-hill only)
========  ==========================  =====================================================

Compute per step is (close to) linear in the knob, so a budget is met by a short measured
calibration (:mod:`ppc_flight.baselines.budget`), never assumed.  NMPC is the exception: IPOPT
stops when it converges, so its budget only caps the iterations (at most
:data:`NMPC_MAX_ITERATIONS`), and its measured compute per step is what the table reports.  ``nmpc`` lives in a module of its
own that needs ``casadi``; where either is missing, asking for it is a one-line
:class:`~ppc_flight.errors.PPCInputError`.
"""

from __future__ import annotations

import contextlib
import importlib
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from ppc_flight.baselines.cem import CEMConfig, CEMPlanner
from ppc_flight.baselines.mppi import MPPIConfig, MPPIPlanner
from ppc_flight.baselines.planner import PlannerController
from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.controller import Controller, RecedingHorizonController, ReplicateHook
from ppc_flight.core.filter import Proposal
from ppc_flight.core.model import HorizonProblem, StateSpaceModel
from ppc_flight.core.schedules import StepSchedule
from ppc_flight.errors import PPCInputError

#: the first horizon's work as a multiple of a later horizon's (every controller alike)
FIRST_FACTOR = 10


@dataclass(frozen=True)
class Setting:
    """One problem as every controller of a comparison sees it (module docstring).
    ``noise_scale`` ``(nu,)`` is the baselines' exploration std (MPPI's sigma, CEM's initial
    spread); ``problem_name`` says which problem it is (``nmpc`` is built for ``"carhill"``)."""

    problem_name: str
    model: StateSpaceModel
    problem: HorizonProblem
    planner: PlannerConfig
    u_init: np.ndarray
    noise_scale: tuple[float, ...]
    proposal: Proposal | None = None
    replicates: ReplicateHook | None = None
    wrap_filter: Callable | None = None
    mppi: MPPIConfig = MPPIConfig()
    cem: CEMConfig = CEMConfig()
    #: the later horizons' problem, where it differs from the first horizon's ``problem``
    later_problem: HorizonProblem | None = None

    @property
    def problems(self) -> tuple[HorizonProblem, HorizonProblem]:
        """(first horizon's problem, later horizons' problem)."""
        return self.problem, self.later_problem or self.problem


@dataclass(frozen=True)
class ControllerSpec:
    """A controller of the registry: its ``knob`` (what ``units`` counts), the smallest and the
    largest ``units``, and ``build(setting, units, stack) -> Controller`` (resources it opens go on
    the :class:`contextlib.ExitStack` ``stack``)."""

    name: str
    knob: str
    min_units: int
    max_units: int
    build: Callable[[Setting, int, contextlib.ExitStack], Controller]


def _scaled(schedule: StepSchedule, factor: float) -> StepSchedule:
    return replace(schedule, hold=int(round(schedule.hold * factor)),
                   every=max(1, int(round(schedule.every * factor))))


def ppc_config(config: PlannerConfig, iterations: int) -> PlannerConfig:
    """PPC with ``iterations`` later SAME iterations and ``FIRST_FACTOR`` times as many on the first
    horizon; the rho schedules scaled alike (so the final rho is the configuration's)."""
    first = FIRST_FACTOR * iterations
    return replace(config, iterations_later=iterations, iterations_first=first,
                   later_schedule=_scaled(config.later_schedule, iterations / config.iterations_later),
                   first_schedule=_scaled(config.first_schedule, first / config.iterations_first))


def _build_ppc(s: Setting, units: int | None, stack: contextlib.ExitStack) -> Controller:
    config = s.planner if units is None else ppc_config(s.planner, units)
    # one core per controller: the baselines plan on one thread, so PPC runs no helper threads
    config = replace(config, helper_threads=0)
    evaluators = config.open_evaluators(s.problems, stack)
    return RecedingHorizonController.from_config(config, s.model, s.problems, evaluators, s.u_init,
                                                 proposal=s.proposal, replicates=s.replicates,
                                                 wrap_filter=s.wrap_filter)


def _baseline(s: Setting, first, later) -> Controller:
    return PlannerController.from_config(s.planner, s.model, (first, later), s.u_init,
                                         proposal=s.proposal, replicates=s.replicates,
                                         wrap_filter=s.wrap_filter)


def _build_mppi(s: Setting, units: int, stack: contextlib.ExitStack) -> Controller:
    later = replace(s.mppi, samples=units, sigma=tuple(s.noise_scale))
    first = replace(later, iterations=FIRST_FACTOR * later.iterations)
    return _baseline(s, MPPIPlanner(s.problems[0], first), MPPIPlanner(s.problems[1], later))


def _build_cem(s: Setting, units: int, stack: contextlib.ExitStack) -> Controller:
    later = replace(s.cem, population=units, init_std=tuple(s.noise_scale))
    first = replace(later, iterations=FIRST_FACTOR * later.iterations)
    return _baseline(s, CEMPlanner(s.problems[0], first), CEMPlanner(s.problems[1], later))


def nmpc_module() -> Any:
    """``ppc_flight.baselines.nmpc``, or a one-line PPCInputError saying what is missing."""
    try:
        return importlib.import_module("ppc_flight.baselines.nmpc")
    except ModuleNotFoundError as e:
        missing = e.name or "?"
        what = ("the NMPC baseline is not in this installation (ppc_flight.baselines.nmpc)"
                if missing.startswith("ppc_flight") else
                f"the NMPC baseline needs '{missing}' (pip install 'ppc-flight[baselines]')")
        raise PPCInputError(f"--controllers nmpc: {what}") from None


def _build_nmpc(s: Setting, units: int, stack: contextlib.ExitStack) -> Controller:
    if s.problem_name != "carhill":
        raise PPCInputError(f"--controllers nmpc: built for car-hill only, not {s.problem_name}")
    nmpc = nmpc_module()
    first, later = s.problems
    config = nmpc.NMPCConfig(max_iterations=units)
    planner = nmpc.NMPCPlanner(first, config)
    return _baseline(s, planner, planner if later is first else nmpc.NMPCPlanner(later, config))


#: the largest IPOPT iteration cap a budget may buy (IPOPT's own default is 3000)
NMPC_MAX_ITERATIONS = 500

CONTROLLERS: dict[str, ControllerSpec] = {
    "ppc": ControllerSpec("ppc", "SAME iterations", 2, 1_000_000, _build_ppc),
    "mppi": ControllerSpec("mppi", "samples", 2, 1_000_000, _build_mppi),
    "cem": ControllerSpec("cem", "population", 4, 1_000_000, _build_cem),
    # IPOPT stops when it converges, so its step time hardly grows with the iteration cap until
    # the cap binds (near the hill top, where the friction's sign(zdot) is not smooth); the cap
    # is bounded so that a flat calibration cannot pick an unbounded one
    "nmpc": ControllerSpec("nmpc", "IPOPT iterations", 1, NMPC_MAX_ITERATIONS, _build_nmpc),
}


def check_available(names: list[str], problem_name: str) -> None:
    """A one-line PPCInputError for a controller that cannot run here (before any long work)."""
    for name in names:
        if name not in CONTROLLERS:
            raise PPCInputError(f"--controllers {name!r}: allowed {', '.join(CONTROLLERS)}")
    if "nmpc" in names:
        if problem_name != "carhill":
            raise PPCInputError(f"--controllers nmpc: built for car-hill only, not {problem_name}")
        nmpc_module()


def build_controller(name: str, setting: Setting, units: int | None,
                     stack: contextlib.ExitStack) -> Controller:
    """Controller ``name`` on ``setting`` with ``units`` of its knob (clipped to its range);
    ``units`` None: PPC exactly as ``setting.planner`` configures it (``"ppc"`` only)."""
    spec = CONTROLLERS[name]
    if units is None:
        if name != "ppc":
            raise PPCInputError(f"controller {name!r} needs a knob ({spec.knob})")
        return spec.build(setting, None, stack)
    return spec.build(setting, int(np.clip(units, spec.min_units, spec.max_units)), stack)
