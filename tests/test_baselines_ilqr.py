"""iLQR against exact answers: on a linear least-squares horizon it must reach the optimum that
numpy (no box) and scipy's bounded least squares (box) compute independently; on the F-16, the
stage model must be the kernel's general-path rollout number for number, the residuals must
square to its cost, the planner's Jacobians must give the gradient that central differences of
the cost give, and a plan must lower the cost; a problem without stages is a one-line error."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from f16_tf_cases import hill_terrain, small_config, straight_problem
from ppc_flight.baselines.ilqr import CountedSteps, ILQRConfig, ILQRPlanner
from ppc_flight.core.filter import FilterState
from ppc_flight.core.model import StagewiseModel, log_reward
from ppc_flight.core.planner import Replicates
from ppc_flight.errors import PPCInputError
from ppc_flight.terrain_following.rollout import rollout
from ppc_flight.terrain_following.stages import NZ_STAGE
from ppc_flight.terrain_following.state import N_SURFACES, NX_SL

# a double integrator z = (position, velocity), u = acceleration held over DT, N intervals;
# residuals: position and velocity off the target, and the control effort
DT, N, TARGET, WEIGHT = 0.5, 6, np.array([1.0, 0.0]), 0.2
AZ = np.array([[1.0, DT], [0.0, 1.0]])
BZ = np.array([0.5 * DT * DT, DT])


def linear_step(x, z, u, i):
    z_next = z @ AZ.T + u[:, :1] * BZ
    r = np.column_stack([z_next - TARGET, WEIGHT * u[:, 0]])
    return z_next, r


def linear_problem(low=-10.0, high=10.0):
    model = StagewiseModel(nz=2, nr=3, start=lambda x: np.asarray(x, float).copy(),
                           step=linear_step, names=("position", "velocity", "effort"))
    return SimpleNamespace(horizon=N, u_low=np.array([low]), u_high=np.array([high]),
                           stagewise=lambda: model)


def stacked_least_squares():
    """``M u + c``: every residual of the horizon as an affine function of u (N,), from z0 = 0."""
    rows, offsets = [], []
    for i in range(N):
        for j in range(2):
            row = np.zeros(N)
            for t in range(i + 1):
                row[t] = (np.linalg.matrix_power(AZ, i - t) @ BZ)[j]
            rows.append(row)
            offsets.append(-TARGET[j])
        effort = np.zeros(N)
        effort[i] = WEIGHT
        rows.append(effort)
        offsets.append(0.0)
    return np.array(rows), np.array(offsets)


def plan(problem, config, x0, u_init):
    posterior = FilterState(np.asarray(x0, float)[None], np.ones(1), 0.0, 1.0)
    return ILQRPlanner(problem, config).plan(u_init, Replicates(posterior, None), None,
                                              np.random.default_rng(0))


EXACT = ILQRConfig(iterations=60, mu_initial=1.0, mu_min=1e-12, tolerance=0.0, restarts=0)


def test_linear_least_squares_optimum_without_a_box():
    m, c = stacked_least_squares()
    best, *_ = np.linalg.lstsq(m, -c, rcond=None)
    result = plan(linear_problem(), EXACT, np.zeros(2), np.zeros((N, 1)))
    assert result.u[:, 0] == pytest.approx(best, abs=1e-6)
    assert result.info["cost"] == pytest.approx(float(np.sum((m @ best + c) ** 2)), rel=1e-9)
    assert result.info["cost"] < result.info["start_cost"]


def test_linear_least_squares_optimum_in_a_box():
    m, c = stacked_least_squares()
    low, high = -0.3, 0.5
    best = lsq_linear(m, -c, bounds=(low, high), tol=1e-12).x
    assert best.min() == pytest.approx(low) and best.max() == pytest.approx(high)  # both bind
    result = plan(linear_problem(low, high), EXACT, np.zeros(2), np.zeros((N, 1)))
    assert result.u[:, 0] == pytest.approx(best, abs=1e-5)


@pytest.fixture(scope="module")
def f16():
    cfg = small_config()
    cfg = replace(cfg, model=replace(cfg.model, replicates="general"))
    problem, x0, u_trim = straight_problem(cfg, hill_terrain())
    x0 = x0.copy()
    x0[11] += 30.0 / 0.3048                     # 30 m above the reference
    rng = np.random.default_rng(3)
    n = problem.horizon
    u = np.clip(np.tile(u_trim, (n, 1)) + rng.normal(0, 1, (n, 4)) * [0.02, 0.5, 0.3, 0.3],
                problem.u_low, problem.u_high)
    return problem, x0, u


def test_f16_stages_are_the_kernels_general_rollout_and_cost(f16):
    problem, x0, u = f16
    model, n = problem.stagewise(), problem.horizon
    states = np.empty((n, NX_SL))
    positions = np.empty((n, 4))
    rollout(x0, np.zeros((n, 3)), False, u, problem.params.rollout, states, np.empty(n),
            np.empty(N_SURFACES), positions, 0)
    z, total = model.start(x0)[None], 0.0
    assert z.shape == (1, NZ_STAGE)
    for i in range(n):
        z, r = model.step(x0, z, u[i][None], i)
        np.testing.assert_array_equal(z[0], np.concatenate([states[i], positions[i]]))
        total += float(np.sum(r * r))
    cost = -log_reward(problem, x0[None], np.zeros((1, n, 3)), u)[0]
    assert total == pytest.approx(cost, rel=1e-12)
    assert cost > 1.0                           # the offset is scored


def test_f16_jacobians_give_the_gradient_of_the_cost(f16):
    problem, x0, u = f16
    planner = ILQRPlanner(problem)
    model = CountedSteps(planner.model)
    tr = planner.rollout(model, x0, u)
    A, B, Rz, Ru = planner.jacobians(model, x0, tr)
    n, adjoint, gradient = problem.horizon, np.zeros(NZ_STAGE), np.empty_like(u)
    for i in range(n - 1, -1, -1):
        gradient[i] = 2 * Ru[i].T @ tr.r[i] + B[i].T @ adjoint
        adjoint = 2 * Rz[i].T @ tr.r[i] + A[i].T @ adjoint
    central = np.empty_like(u)
    for i in range(n):
        for j in range(4):
            h = 1e-4 * (problem.u_high[j] - problem.u_low[j])
            up, down = u.copy(), u.copy()
            up[i, j] += h
            down[i, j] -= h
            central[i, j] = (planner.rollout(model, x0, up).cost
                             - planner.rollout(model, x0, down).cost) / (2 * h)
    # (the tables are piecewise linear: one-sided and central differences differ by ~1e-4)
    assert np.abs(gradient - central).max() < 1e-3 * np.abs(central).max()


def test_f16_plan_lowers_the_cost_and_counts_its_rollouts(f16):
    problem, x0, u = f16
    result = plan(problem, ILQRConfig(iterations=10), x0, u)
    assert result.info["cost"] < 0.5 * result.info["start_cost"]
    assert (result.u <= problem.u_high).all() and (result.u >= problem.u_low).all()
    # a rollout of each start, and per iteration 16 x (1 + 17 + 4) - 17 Jacobian rows plus a
    # rollout per try
    per_iteration = (problem.horizon * (1 + NZ_STAGE + 4) - NZ_STAGE) / problem.horizon
    assert result.evaluations >= (len(result.info["costs"])
                                  + result.info["iterations"] * per_iteration)


def test_f16_further_starts_only_improve_on_the_warm_start(f16):
    """With the same iterations, the plan of several starts costs no more than the warm start's
    alone, whose record is the first start's; the iterations obey the start rule."""
    problem, x0, u = f16
    budget, tolerance = 25, 1e-2
    single = plan(problem, ILQRConfig(iterations=budget, tolerance=tolerance, restarts=0), x0, u)
    several = plan(problem, ILQRConfig(iterations=budget, tolerance=tolerance), x0, u)
    assert several.info["costs"][0] == single.info["cost"]
    assert several.info["start_iterations"][0] == single.info["iterations"]
    assert len(several.info["costs"]) >= 2
    assert several.info["cost"] == min(several.info["costs"]) <= single.info["cost"]
    _check_start_rule(several.info["start_iterations"], budget)


def _check_start_rule(its, budget):
    """Every start after the first began with iterations left at least the mean so far, the
    plan stopped only when they were not, and it took no more than its budget."""
    for k in range(1, len(its)):
        done = sum(its[:k])
        assert budget - done >= 1 and budget - done >= done / k
    done = sum(its)
    assert done <= budget and (budget - done < 1 or budget - done < done / len(its))


def test_linear_least_squares_starts_spend_the_budget_and_find_the_optimum():
    m, c = stacked_least_squares()
    best, *_ = np.linalg.lstsq(m, -c, rcond=None)
    config = replace(EXACT, iterations=33, restarts=1000, restart_spread=0.1)
    result = plan(linear_problem(), config, np.zeros(2), np.zeros((N, 1)))
    assert len(result.info["costs"]) >= 2
    _check_start_rule(result.info["start_iterations"], 33)
    assert result.info["iterations"] == sum(result.info["start_iterations"])
    assert result.u[:, 0] == pytest.approx(best, abs=1e-6)


def test_a_problem_without_stages_is_one_line():
    with pytest.raises(PPCInputError, match="iLQR baseline needs .* stagewise"):
        ILQRPlanner(SimpleNamespace(u_low=np.zeros(1), u_high=np.ones(1), horizon=3))



@pytest.mark.parametrize("where", ["rollout", "jacobians"])
@pytest.mark.parametrize("warm", [0.0, 2.5])
def test_a_start_the_model_does_not_survive_ends_at_once_and_loses(warm, where):
    """Where the double integrator overflows for a first control above 2 (a NaN residual) in
    its rollouts or only in its Jacobians' batches, a start there ends (a failed rollout counts
    one iteration) and never wins: from a surviving warm start (0) or a failing one (2.5) the
    plan is the optimum."""
    def fragile_step(x, z, u, i):
        z_next, r = linear_step(x, z, u, i)
        if i == 0 and (where == "rollout" or z.shape[0] > 1):
            r[u[:, 0] > 2.0] = np.nan
        return z_next, r

    problem = linear_problem(low=-3.0, high=3.0)
    model = StagewiseModel(nz=2, nr=3, start=lambda x: np.asarray(x, float).copy(),
                           step=fragile_step, names=("position", "velocity", "effort"))
    problem.stagewise = lambda: model
    config = replace(EXACT, iterations=60, restarts=1000, restart_spread=0.5)
    result = plan(problem, config, np.zeros(2), np.full((N, 1), warm))
    costs = np.array(result.info["costs"])
    its = np.array(result.info["start_iterations"])
    failed = ~np.isfinite(costs) if where == "rollout" else its == 1
    assert failed.any() and not failed.all()
    assert failed[0] == (warm > 2.0)
    assert (its[failed] == 1).all()
    if where == "jacobians":        # the failed starts end on their start's finite cost
        assert np.isfinite(costs).all()
        assert (np.array(result.info["accepted"])[failed] == 0).all()
    _check_start_rule(result.info["start_iterations"], 60)
    assert result.info["cost"] == np.min(costs[np.isfinite(costs)])
    m, c = stacked_least_squares()
    best, *_ = np.linalg.lstsq(m, -c, rcond=None)
    assert best[0] < 2.0
    assert result.u[:, 0] == pytest.approx(best, abs=1e-6)
