"""Problem-agnostic Particle Predictive Control: model contract, particle filter, SAME planner,
annealing schedules, warm starts, replicate evaluators, the shared planner settings, the
Controller and Plant protocols, the receding-horizon controller and the closed loop.

Nothing here imports a problem (``carhill``, ``aircraft``, ``terrain``, ``terrain_following``).
"""

from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.controller import (ControlStep, Controller, Decision, RecedingHorizonController,
                                        ResumableController, TakenStep)
from ppc_flight.core.evaluators import InProcessEvaluator, PoolEvaluator
from ppc_flight.core.filter import (BootstrapProposal, FilterState, ParticleFilter, PredictiveMixture,
                                    PriorMixture)
from ppc_flight.core.loop import ClosedLoop, Plant, ReplayMismatch, run_closed_loop, step_streams
from ppc_flight.core.model import HorizonProblem, StateSpaceModel, log_reward
from ppc_flight.core.same import ChainState, SameConfig, SameDiagnostics, SamePlanner
from ppc_flight.core.schedules import ArraySchedule, StepSchedule
from ppc_flight.core.warmstart import WARM_STARTS, shift_append_zero, shift_repeat_last

__all__ = [
    "ArraySchedule", "BootstrapProposal", "ChainState", "ClosedLoop", "ControlStep", "Controller",
    "Decision", "FilterState", "HorizonProblem", "InProcessEvaluator", "ParticleFilter", "Plant",
    "PlannerConfig", "PoolEvaluator", "PredictiveMixture", "PriorMixture",
    "RecedingHorizonController", "ReplayMismatch", "ResumableController", "SameConfig",
    "SameDiagnostics", "SamePlanner", "StateSpaceModel", "StepSchedule", "TakenStep", "WARM_STARTS",
    "log_reward", "run_closed_loop", "shift_append_zero", "shift_repeat_last", "step_streams",
]
