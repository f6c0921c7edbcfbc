"""Baseline controllers against the same Controller protocol as PPC: MPPI, CEM (and gradient NMPC
in :mod:`ppc_flight.baselines.nmpc` where it is installed), each a :class:`planner.Planner` run on
PPC's own particle filter by :class:`planner.PlannerController`; :mod:`registry` names them and
sizes them to a compute budget (:mod:`budget`)."""

from ppc_flight.baselines.cem import CEMConfig, CEMPlanner
from ppc_flight.baselines.mppi import MPPIConfig, MPPIPlanner
from ppc_flight.baselines.planner import PlanResult, Planner, PlannerController, PlannerStep
from ppc_flight.baselines.registry import CONTROLLERS, Setting, build_controller

__all__ = ["CEMConfig", "CEMPlanner", "CONTROLLERS", "MPPIConfig", "MPPIPlanner", "PlanResult",
           "Planner", "PlannerController", "PlannerStep", "Setting", "build_controller"]
