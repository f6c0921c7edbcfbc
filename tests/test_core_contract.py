"""The kernel contract is checked before any core code compiles: a plain Python kernel, params numba
cannot pass, wrong shapes, or a kernel that does not compile for the contract's arguments are one
line naming the problem and the function (what a user sees instead of a numba traceback from
inside the core)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from linear_problem import LinearHorizon, LinearModel, linear_kernel

from ppc_flight.core import InProcessEvaluator, PoolEvaluator, Setting
from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.model import ProblemContractError, check_problem
from ppc_flight.util.jit import kernel


def python_kernel(x0, v, u, p, memo, out):
    out[:] = 0.0


@kernel
def reads_a_missing_field(x0, v, u, p, memo, out):
    for b in range(x0.shape[0]):
        out[b] = p.missing_field


@dataclass(frozen=True)
class Broken(LinearHorizon):
    """The linear problem with one part of the contract replaced."""

    broken_kernel: object = None
    broken_params: object = None
    broken_disturbances: tuple | None = None
    low: tuple = (-50.0,)

    @property
    def kernel(self):
        return self.broken_kernel or linear_kernel

    @property
    def params(self):
        return self.broken_params if self.broken_params is not None else super().params

    @property
    def u_low(self):
        return np.array(self.low)

    def sample_disturbances(self, n, rng):
        if self.broken_disturbances is not None:
            return np.zeros(self.broken_disturbances)
        return super().sample_disturbances(n, rng)


@pytest.mark.parametrize("problem, needles", [
    (Broken(broken_kernel=python_kernel),
     ["kernel python_kernel is not a numba function", "@ppc_flight.util.jit.kernel"]),
    (Broken(broken_params={"a": 1.1, "q": 1.0}), ["params is a dict", "NamedTuple"]),
    (Broken(broken_params=[1.1, 1.0, 0.3]), ["params is a list"]),
    (Broken(low=(-1.0, -1.0)), ["u_low has shape (2,)", "(nu,) = (1,)"]),
    (Broken(low=(60.0,)), ["u_low", "exceeds u_high"]),
    (Broken(broken_disturbances=(2, 3)), ["sample_disturbances(2, rng) has shape (2, 3)",
                                          "(2, 3, 1)"]),
    (Broken(broken_kernel=reads_a_missing_field, broken_params=np.zeros(3)),
     ["kernel reads_a_missing_field does not compile", "x0 (2, 1)",
      "Unknown attribute 'missing_field'", "test_core_contract.py\", line"]),
])
def test_a_broken_contract_is_one_line_naming_what_is_wrong(problem, needles):
    with pytest.raises(ProblemContractError) as e:
        check_problem(problem)
    message = str(e.value)
    assert "\n" not in message and message.startswith("problem Broken: ")
    for needle in needles:
        assert needle in message


@pytest.mark.parametrize("make", [
    lambda p: InProcessEvaluator(p),
    lambda p: PoolEvaluator(p, 1, 4),
    lambda p: Setting(LinearModel(), p, PlannerConfig(), np.zeros((3, 1)), (1.0,)),
])
def test_evaluators_and_settings_check_before_anything_runs(make):
    with pytest.raises(ProblemContractError, match="not a numba function"):
        make(Broken(broken_kernel=python_kernel))


def test_the_shipped_problems_meet_the_contract():
    from ppc_flight.carhill.config import load_config
    from ppc_flight.carhill.problem import horizon_problems

    check_problem(LinearHorizon())
    for problem in horizon_problems(load_config("paper-open")):
        check_problem(problem)
