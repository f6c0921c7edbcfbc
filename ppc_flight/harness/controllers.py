"""Controllers as registry entries, and the knob that sizes each one to a compute budget.

A :class:`ControllerSpec` is registered under the entry-point group ``ppc_flight.controllers``
(:mod:`ppc_flight.harness.registry`): its name, its **knob** (what ``units`` counts), the knob's
range and ``build(setting, units, stack) -> Controller``, which turns a problem's
:class:`~ppc_flight.core.setting.Setting` into a
:class:`~ppc_flight.core.controller.RecedingHorizonController` with its planner.  The built-in
ones:

========  ==========================  =====================================================
name      knob (``units``)            what the first horizon gets
========  ==========================  =====================================================
ppc       SAME iterations, later      ``FIRST_FACTOR`` x the iterations (schedules scaled)
mppi      K samples per iteration     ``FIRST_FACTOR`` iterations (later: one)
cem       population per iteration   ``FIRST_FACTOR`` x the iterations
nmpc      IPOPT iterations per start  the same (problems with a CasADi model only)
========  ==========================  =====================================================

Compute per step is (close to) linear in the knob, so a budget is met by a short measured
calibration (:mod:`ppc_flight.baselines.budget`), never assumed.  A new controller is one planner
class (:class:`~ppc_flight.core.planner.Planner`) and one :class:`ControllerSpec`.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, replace
from typing import Any, Callable

from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.controller import Controller, RecedingHorizonController
from ppc_flight.core.schedules import StepSchedule
from ppc_flight.core.setting import Setting

#: the first horizon's work as a multiple of a later horizon's (every controller alike)
FIRST_FACTOR = 10


@dataclass(frozen=True)
class ControllerSpec:
    """A controller of the registry (module docstring).  ``build(setting, units, stack)`` with
    ``units`` in ``[min_units, max_units]``, or None for a controller that is ``configured`` by
    the setting itself (PPC: ``setting.planner``); resources it opens go on the
    :class:`contextlib.ExitStack` ``stack``.  ``settings`` are its fixed settings (a config
    dataclass, part of a comparison's fingerprint), ``needs_symbolic`` says it needs the
    problem's CasADi model, and ``check()`` raises a one-line
    :class:`~ppc_flight.errors.PPCInputError` when something it needs is not installed."""

    name: str
    knob: str
    min_units: int
    max_units: int
    build: Callable[[Setting, int | None, contextlib.ExitStack], Controller]
    settings: Any = None
    configured: bool = False
    needs_symbolic: bool = False
    check: Callable[[], None] | None = None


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
    s = replace(s, planner=config)
    return RecedingHorizonController.ppc(s, config.open_evaluators(s.problems, stack))


#: PPC's registry entry (entry point ``ppc_flight.controllers``): SAME with the setting's settings
PPC = ControllerSpec("ppc", "SAME iterations", 2, 1_000_000, _build_ppc, configured=True)


def baseline(setting: Setting, first, later) -> Controller:
    """The controller of a baseline's planners (first horizon, later horizons) on ``setting``."""
    return RecedingHorizonController.for_setting(setting, (first, later))
