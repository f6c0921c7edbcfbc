"""Gradient NMPC baseline (CasADi + IPOPT) on the car up the hill: it plans on the problem's own
dynamics and reward (symbolic model = numba kernel to 1e-12, NLP cost = -log r), reaches the DP
optimum of the first horizon from the guesses in the push-back basin, gets stuck from the
saturated push in the 'hard' car (restarts escape), and its closed loop is deterministic."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

ca = pytest.importorskip("casadi", reason="the NMPC baseline needs CasADi (pip install casadi)")

from ppc_flight.baselines.nmpc import NMPCConfig, NMPCPlanner  # noqa: E402
from ppc_flight.carhill import dp, dynamics, symbolic  # noqa: E402
from ppc_flight.carhill.config import load_config  # noqa: E402
from ppc_flight.carhill.problem import CarHorizon  # noqa: E402
from ppc_flight.core.filter import FilterState  # noqa: E402
from ppc_flight.core.model import log_reward  # noqa: E402
from ppc_flight.core.planner import Replicates  # noqa: E402
from ppc_flight.errors import ConfigError  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
import nmpc_carhill  # noqa: E402


def _configs():
    paper, hard = load_config("paper"), load_config("hard")
    open_none = replace(paper, reward=replace(paper.reward, constraint="none", box="open_top"))
    clamp = replace(hard, reward=replace(hard.reward, constraint="clamp"))
    return {"paper": paper, "hard": hard, "paper-none-open": open_none, "hard-clamp": clamp}


CONFIGS = _configs()


def _point(x0):
    return Replicates(FilterState(np.asarray(x0, float)[None], np.ones(1), 0.0, 1.0), None)


@pytest.mark.parametrize("name", ["paper", "hard"])
def test_symbolic_dynamics_equal_the_numba_kernel(name):
    p = dynamics.pack_params(CONFIGS[name].model, CONFIGS[name].reward, "none")
    x, u, v = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("v")
    step = ca.Function("step", [x, u, v], [ca.vertcat(*symbolic.euler_step(x[0], x[1], u, v, p))])
    interval = symbolic.interval_function(p)
    rng = np.random.default_rng(7)
    states = np.column_stack([rng.uniform(-1.5, 1.5, 300), rng.uniform(-3.0, 3.0, 300)])
    states[:20, 0], states[20:40, 1] = 0.0, 0.0          # the branch points of h' and sign
    for (z, zd), ui, vi in zip(states, rng.uniform(-5, 5, 300), rng.uniform(0, 0.1, 300)):
        want = dynamics.euler_step(z, zd, ui, vi, p)
        np.testing.assert_allclose(step([z, zd], ui, vi).full().ravel(), want, rtol=0, atol=1e-12)
        zi, zdi, _ = dynamics.interval(z, zd, ui, vi, p)
        np.testing.assert_allclose(interval([z, zd], ui, vi)[0].full().ravel(), [zi, zdi],
                                   rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", list(CONFIGS))
def test_nlp_cost_is_minus_the_problems_log_reward(name):
    """Nominal friction from the start: cost = -log r wherever log r is finite (the penalty
    included); where the kernel rejects, the NLP's state constraints are violated."""
    cfg = CONFIGS[name]
    prob = CarHorizon(cfg)
    planner = NMPCPlanner(prob, NMPCConfig())
    x0, n, um = np.asarray(cfg.model.start), prob.horizon, cfg.model.u_max
    rng = np.random.default_rng(3)
    sequences = [rng.uniform(-um, um, (n, 1)) for _ in range(20)]
    sequences += [np.full((n, 1), um), np.full((n, 1), -um), np.zeros((n, 1))]
    rejected = 0
    for u in sequences:
        lr = prob.deterministic_log_reward(x0, u)
        if np.isfinite(lr):
            assert planner.cost(x0, u) == pytest.approx(-lr, rel=1e-12, abs=1e-12)
            if cfg.reward.constraint in ("reject", "clamp"):
                assert planner.violation(x0, u) == 0.0
        else:
            rejected += 1
            assert planner.violation(x0, u) > 0.0
    assert cfg.reward.constraint != "reject" or rejected > 0   # both branches exercised


def test_expected_cost_over_scenarios_is_the_mean_of_minus_log_r():
    cfg = CONFIGS["hard"]
    prob = CarHorizon(cfg)
    planner = NMPCPlanner(prob, NMPCConfig(scenarios=3))
    rng = np.random.default_rng(5)
    x0 = np.asarray(cfg.model.start) + 0.05 * rng.standard_normal((3, 2))
    v = prob.sample_disturbances(3, rng)
    u = rng.uniform(-4, 4, (prob.horizon, 1))
    assert planner.cost(x0, u, v[:, :, 0]) == pytest.approx(-np.mean(log_reward(prob, x0, v, u)),
                                                           rel=1e-12)


@pytest.fixture(scope="module")
def dp_optimum():
    return {name: dp.horizon_optimum(CONFIGS[name], cells=(200, 200), levels=41).value
            for name in ("paper", "hard")}


@pytest.mark.parametrize("name", ["paper", "hard"])
def test_first_plan_from_rest_reaches_the_dp_optimum(name, dp_optimum):
    """From u = 0 NMPC's first plan is at least the DP optimum less ``optimal_rel_tol`` (measured:
    it beats the 200 x 200 x 41 lattice, which discretises the controls: paper -22.496 vs -22.529,
    hard -242.40 vs -243.26; against 800 x 800 x 81: -22.504 and -242.406)."""
    cfg = CONFIGS[name]
    prob = CarHorizon(cfg)
    x0 = np.asarray(cfg.model.start)
    res = NMPCPlanner(prob, NMPCConfig()).plan(np.zeros((prob.horizon, 1)), _point(x0), x0,
                                               np.random.default_rng(0))
    assert res.info["solved"] and res.info["feasible"]
    lr = prob.deterministic_log_reward(x0, res.u)
    assert lr == pytest.approx(-res.info["cost"], rel=1e-6)   # IPOPT's gaps ~1e-8
    assert lr >= dp_optimum[name] - cfg.experiment.optimal_rel_tol * abs(dp_optimum[name])
    if name == "hard":
        assert res.u[0, 0] < 0.0           # the push-back first


def test_hard_car_from_the_saturated_push_is_stuck_and_restarts_escape(dp_optimum):
    """The hard car's local optimum: from all +u_max IPOPT keeps the greedy push
    (log r -316.8, 30 % below the optimum); the restarts' -u_max face finds the back-swing."""
    cfg = CONFIGS["hard"]
    prob = CarHorizon(cfg)
    x0, opt = np.asarray(cfg.model.start), dp_optimum["hard"]
    tol = cfg.experiment.optimal_rel_tol * abs(opt)
    push = np.full((prob.horizon, 1), cfg.model.u_max)
    stuck = NMPCPlanner(prob, NMPCConfig(restarts=0)).plan(push, _point(x0), x0,
                                                          np.random.default_rng(0))
    assert prob.deterministic_log_reward(x0, stuck.u) < opt - tol
    escaped = NMPCPlanner(prob, NMPCConfig(restarts=2)).plan(push, _point(x0), x0,
                                                             np.random.default_rng(0))
    assert escaped.info["best_start"] == 2
    assert prob.deterministic_log_reward(x0, escaped.u) >= opt - tol
    assert escaped.evaluations == sum(escaped.info["iterations"])


@pytest.mark.parametrize("budget", [5, 40, 150])
def test_a_plan_spends_its_iterations_on_starts_and_more_never_costs_more(budget):
    """The first start runs to convergence whatever the budget; further starts are begun while the
    iterations left are at least the mean a start has taken (checked from the per-start counts),
    within the budget; and a larger budget solves the same starts (the last one perhaps with a
    higher cap) and more, so its plan costs no more than any of them."""
    cfg = CONFIGS["hard"]
    prob = CarHorizon(cfg)
    x0 = np.asarray(cfg.model.start)
    push = np.full((prob.horizon, 1), cfg.model.u_max)

    def plan(iterations):
        return NMPCPlanner(prob, NMPCConfig(plan_iterations=iterations)).plan(
            push, _point(x0), x0, np.random.default_rng(3))

    res, more = plan(budget), plan(2 * budget)
    its = res.info["iterations"]
    assert res.info["statuses"][0] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert res.evaluations == sum(its)
    for k in range(1, len(its)):
        done = sum(its[:k])
        assert budget - done >= 1 and budget - done >= done / k
        assert its[k] <= budget - done
    done = sum(its)
    assert budget - done < 1 or budget - done < done / len(its)
    same = len(its) - 1
    assert (len(its) >= 2) == (budget - its[0] >= its[0])
    assert len(more.info["iterations"]) >= len(its)
    assert more.info["iterations"][:same] == its[:same]
    assert more.info["costs"][:same] == res.info["costs"][:same]
    assert more.info["cost"] <= min(res.info["costs"][:max(same, 1)])


def test_closed_loop_is_deterministic_for_a_seed_and_climbs():
    cfg = replace(CONFIGS["hard"], experiment=replace(CONFIGS["hard"].experiment, steps=25))
    planner = NMPCPlanner(CarHorizon(cfg), NMPCConfig())
    a = nmpc_carhill.episode(cfg, planner, seed=4)
    b = nmpc_carhill.episode(cfg, planner, seed=4)
    assert a["controls"] == b["controls"] and a["states"] == b["states"]
    assert a["controls"][0] < 0.0                   # the back-swing
    assert a["time_to_goal_s"] is not None and a["time_to_goal_s"] <= 2.5


def test_config_is_validated():
    with pytest.raises(ConfigError):
        NMPCConfig(max_iterations=0)
    with pytest.raises(ConfigError):
        NMPCConfig(scenarios=0)
