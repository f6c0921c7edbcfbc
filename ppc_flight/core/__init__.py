"""Problem-agnostic Particle Predictive Control: model contract, particle filter, SAME planner,
annealing schedules, warm starts, replicate evaluators and the receding-horizon controller.

Nothing here imports a problem (``carhill``, ``f16``, ``terrain``).
"""

from ppc_flight.core.controller import ControlStep, RecedingHorizonController
from ppc_flight.core.evaluators import InProcessEvaluator, PoolEvaluator
from ppc_flight.core.filter import (BootstrapProposal, FilterState, ParticleFilter, PredictiveMixture,
                                    PriorMixture)
from ppc_flight.core.model import HorizonProblem, StateSpaceModel, log_reward
from ppc_flight.core.same import ChainState, SameConfig, SameDiagnostics, SamePlanner
from ppc_flight.core.schedules import ArraySchedule, StepSchedule
from ppc_flight.core.warmstart import WARM_STARTS, shift_append_zero, shift_repeat_last

__all__ = [
    "ArraySchedule", "BootstrapProposal", "ChainState", "ControlStep", "FilterState",
    "HorizonProblem", "InProcessEvaluator", "ParticleFilter", "PoolEvaluator", "PredictiveMixture",
    "PriorMixture", "RecedingHorizonController", "SameConfig", "SameDiagnostics", "SamePlanner",
    "StateSpaceModel", "StepSchedule", "WARM_STARTS", "log_reward", "shift_append_zero",
    "shift_repeat_last",
]
