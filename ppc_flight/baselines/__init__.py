"""Baseline planners of the one planner protocol (:class:`ppc_flight.core.planner.Planner`): MPPI,
CEM and gradient NMPC (:mod:`ppc_flight.baselines.nmpc`, for problems with a CasADi model; it
needs ``casadi``).  Each runs on PPC's own particle filter in the one receding-horizon controller
and is a registry entry (``CONTROLLER``, entry points ``ppc_flight.controllers``); :mod:`budget`
sizes a controller to a compute budget."""

from ppc_flight.baselines.cem import CEMConfig, CEMPlanner
from ppc_flight.baselines.mppi import MPPIConfig, MPPIPlanner

__all__ = ["CEMConfig", "CEMPlanner", "MPPIConfig", "MPPIPlanner"]
