"""MPPI and CEM against exact answers: on the deterministic linear-quadratic horizon problem of
``linear_problem`` (no disturbance, a known start) the expected-reward cost is a quadratic in u
whose minimiser is closed-form (``marginal_map(y, noise=False)``); MPPI's weighted mean must
approach it, CEM's elites must shrink onto it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from linear_problem import LinearHorizon, marginal_map, posterior_of_x

from ppc_flight.baselines.cem import CEMConfig, CEMPlanner
from ppc_flight.baselines.mppi import MPPIConfig, MPPIPlanner, moving_average
from ppc_flight.baselines.planner import ExpectedCost
from ppc_flight.core.filter import FilterState
from ppc_flight.core.planner import Replicates

Y = np.array([1.5])


class NoNoise(LinearHorizon):
    def sample_disturbances(self, n, rng):
        return np.zeros((n, self.horizon, 1))


def point_posterior() -> FilterState:
    m, _ = posterior_of_x(Y[0])
    return FilterState(np.array([[m]]), np.ones(1), 0.0, 1.0)


def optimum() -> np.ndarray:
    return marginal_map(Y[0], noise=False)


def test_expected_cost_is_minus_the_log_reward_of_a_deterministic_problem():
    problem, post = NoNoise(), point_posterior()
    u = np.random.default_rng(1).normal(size=(5, problem.horizon, 1))
    cost = ExpectedCost.draw(problem, post, 3, np.random.default_rng(0))(u)
    x0 = post.particles[0, 0]
    for k in range(5):
        x, ref = x0, 0.0
        for t in range(problem.horizon):
            x = 1.1 * x + u[k, t, 0]
            ref += x * x + 0.3 * u[k, t, 0] ** 2
        assert cost[k] == pytest.approx(ref, rel=1e-12)


def test_mppi_weighted_mean_approaches_the_minimiser():
    problem, post, target = NoNoise(), point_posterior(), optimum()
    config = MPPIConfig(samples=2000, iterations=40, replicates=1, sigma=(0.3,), temperature=0.05)
    result = MPPIPlanner(problem, config).plan(np.zeros((problem.horizon, 1)), Replicates(post, None), Y,
                                              np.random.default_rng(0))
    start_error = np.abs(target).max()
    assert np.abs(result.u[:, 0] - target).max() < 0.02 * start_error + 0.01
    assert result.evaluations == 2000 * 40
    assert result.info["best_cost"][-1] <= result.info["best_cost"][0]


def test_mppi_smoothing_and_clipping_keep_the_plan_in_the_box():
    problem = replace(NoNoise(), u_box=0.1)
    config = MPPIConfig(samples=200, iterations=5, sigma=(1.0,), smoothing=3)
    u = MPPIPlanner(problem, config).plan(np.zeros((problem.horizon, 1)),
                                         Replicates(point_posterior(), None), Y,
                                         np.random.default_rng(0)).u
    assert np.all(np.abs(u) <= 0.1)
    assert moving_average(np.ones((4, 1)), 3).ravel().tolist() == [1.0] * 4


def test_cem_elites_shrink_onto_the_minimiser():
    problem, post, target = NoNoise(), point_posterior(), optimum()
    config = CEMConfig(population=400, elite_fraction=0.1, iterations=30, replicates=1,
                       init_std=(2.0,), std_floor=1e-4)
    result = CEMPlanner(problem, config).plan(np.zeros((problem.horizon, 1)), Replicates(post, None), Y,
                                             np.random.default_rng(0))
    assert np.abs(result.u[:, 0] - target).max() < 0.01
    spread = result.info["std"]
    assert spread[-1] < 0.01 * spread[0]


def test_cem_std_floor_holds():
    config = CEMConfig(population=100, iterations=20, replicates=1, std_floor=0.2)
    result = CEMPlanner(NoNoise(), config).plan(np.zeros((3, 1)), Replicates(point_posterior(), None), Y,
                                               np.random.default_rng(0))
    assert min(result.info["std"]) >= 0.2


@pytest.mark.parametrize("started, used, left, expected", [
    (0, 0, 0, True),         # the first start always begins
    (2, 10, 5, True),        # left equals the mean a start took: another begins
    (2, 10, 4, False),       # one iteration short of it
    (4, 2, 1, True),         # at least one left, at least the mean (0.5)
    (4, 2, 0, False),        # nothing left
])
def test_another_start_begins_at_the_mean_iterations_of_a_start(started, used, left, expected):
    from ppc_flight.baselines.planner import another_start

    assert another_start(started, used, left) is expected
