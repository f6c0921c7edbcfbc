"""Problem-agnostic Particle Predictive Control: model contract, particle filter, SAME planner,
annealing schedules, warm starts, replicate evaluators, the shared planner settings, the one
planner protocol, the Controller and Plant protocols, the receding-horizon controller, the closed
loop and its episodes, simulated systems and the statistics of results.

Nothing here imports a problem (``carhill``, ``aircraft``, ``terrain``, ``terrain_following``).
"""

from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.controller import (ControlStep, Controller, Decision, RecedingHorizonController,
                                        ResumableController, TakenStep)
from ppc_flight.core.episode import episode_streams, run_episode
from ppc_flight.core.evaluators import InProcessEvaluator, PoolEvaluator
from ppc_flight.core.filter import (BootstrapProposal, FilterState, ParticleFilter, PredictiveMixture,
                                    PriorMixture)
from ppc_flight.core.loop import ClosedLoop, Plant, ReplayMismatch, run_closed_loop, step_streams
from ppc_flight.core.model import (HorizonProblem, StagewiseModel, StateSpaceModel, SymbolicModel,
                                   log_reward)
from ppc_flight.core.planner import Plan, Planner, Replicates
from ppc_flight.core.same import ChainState, SameConfig, SameDiagnostics, SamePlanner
from ppc_flight.core.schedules import ArraySchedule, StepSchedule
from ppc_flight.core.setting import Setting
from ppc_flight.core.step_log import StepLog
from ppc_flight.core.system import GaussianNoise, KernelHorizon, SimulatedModel, SimulatedPlant
from ppc_flight.core.warmstart import WARM_STARTS, shift_append_zero, shift_repeat_last

__all__ = [
    "ArraySchedule", "BootstrapProposal", "ChainState", "ClosedLoop", "ControlStep", "Controller",
    "Decision", "FilterState", "GaussianNoise", "HorizonProblem", "InProcessEvaluator",
    "KernelHorizon", "ParticleFilter", "Plan", "Plant", "Planner", "PlannerConfig",
    "PoolEvaluator", "PredictiveMixture", "PriorMixture", "RecedingHorizonController",
    "ReplayMismatch", "Replicates", "ResumableController", "SameConfig", "SameDiagnostics",
    "SamePlanner", "Setting", "SimulatedModel", "SimulatedPlant", "StagewiseModel",
    "StateSpaceModel", "StepLog", "StepSchedule", "SymbolicModel", "TakenStep", "WARM_STARTS",
    "episode_streams", "log_reward",
    "run_closed_loop", "run_episode", "shift_append_zero", "shift_repeat_last", "step_streams",
]
