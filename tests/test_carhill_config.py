"""Car-hill readings: the paper's sampler as written, the first-horizon start u0, the box."""

from __future__ import annotations

import contextlib
from dataclasses import replace

import numpy as np
import pytest

from ppc_flight.carhill import dynamics
from ppc_flight.carhill.config import NAMED, load_config, with_overrides
from ppc_flight.carhill.episode import closed_loop_metrics, initial_controls
from ppc_flight.carhill.problem import CarHorizon, horizon_problems, setting
from ppc_flight.core import RecedingHorizonController


def test_paper_sampler_is_algorithms_1_to_3_as_written():
    for name in NAMED:
        cfg = with_overrides(load_config(name), sampler="paper")
        for same in (cfg.planner.same, cfg.planner.later_same):
            assert (same.sampler, same.proposal, same.step_scaling, same.estimate,
                    same.control_box) == ("paper", "all", "constant", "last", "reject")


def test_paper_open_is_the_paper_car_with_the_open_top_its_q_and_the_papers_later_sampler():
    paper, open_ = load_config("paper"), load_config("paper-open")
    assert open_.model == paper.model and open_.experiment == paper.experiment
    assert open_.reward == replace(paper.reward, box="open_top", q=(1.0, 0.01),
                                   q_scale_later=100.0)
    # the tempered first horizon with fewer chains over fewer iterations, its plan on the box faces
    assert replace(open_.planner.same, chains=12, temper_fraction=0.26,
                   estimate="final_mean") == paper.planner.same
    assert (open_.planner.same.chains, open_.planner.same.temper_fraction,
            open_.planner.same.estimate) == (8, 0.2, "final_mean_faces")
    exact = with_overrides(paper, sampler="paper").planner.same_later
    fields = ("sampler", "proposal", "step_scaling", "estimate", "control_box")
    assert [getattr(open_.planner.same_later, f) for f in fields] == [getattr(exact, f)
                                                                      for f in fields]
    assert open_.planner.same_later.step_size == (0.25,)
    assert replace(open_.planner, same=paper.planner.same,
                   same_later=paper.planner.same_later) == paper.planner


def test_later_horizons_plan_with_q_scaled_and_the_first_with_q():
    cfg = load_config("paper-open")
    first, later = horizon_problems(cfg)
    assert first.config is cfg and later.config.reward.q == (100.0, 1.0)
    rng = np.random.default_rng(3)
    x0 = np.column_stack([rng.uniform(-0.6, 0.9, 40), rng.uniform(-1.0, 1.0, 40)])
    v = first.sample_disturbances(40, rng)
    u = rng.uniform(-5.0, 5.0, (20, 1))
    r = {}
    for name, p in (("first", first), ("later", later)):
        r[name] = np.empty(40)
        p.kernel(x0, v, u, p.params, p.new_memo(), r[name])
    finite = np.isfinite(r["first"])
    assert finite.sum() > 10 and np.array_equal(finite, np.isfinite(r["later"]))
    # the later reward is (21) raised to the power 100: log r scaled, the same box rejections
    np.testing.assert_allclose(r["later"][finite], 100.0 * r["first"][finite], rtol=1e-12)
    one, two = horizon_problems(load_config("hard"))
    assert one is two                                      # factor 1: one problem


def test_the_controller_plans_later_horizons_with_the_later_problem():
    cfg = load_config("paper-open")
    problems = horizon_problems(cfg)
    with contextlib.ExitStack() as stack:
        evaluators = cfg.planner.open_evaluators(problems, stack)
        assert evaluators[0] is not evaluators[1]
        controller = RecedingHorizonController.ppc(setting(cfg), evaluators)
    planners = controller.first_planner, controller.later_planner
    assert [p.problem for p in planners] == list(problems)
    assert [p.evaluator for p in planners] == list(evaluators)


def test_open_top_drops_only_the_upper_position_bound():
    cfg = load_config("paper")
    full, top = dynamics.planner_params(cfg), dynamics.planner_params(
        replace(cfg, reward=replace(cfg.reward, box="open_top")))
    assert full.z_hi == 1.0 and top.z_hi == np.inf
    assert full._replace(z_hi=np.inf) == top
    # a replicate beyond the hill top is rejected with the full box only
    x0 = np.array([[0.95, 0.3]])
    v = np.full((1, 20, 1), 0.05)
    u = np.full((20, 1), 1.5)            # rolls on past z = 1, well inside the velocity box
    out = {}
    for name, c in (("full", cfg), ("open_top", replace(cfg, reward=replace(cfg.reward, box="open_top")))):
        r = np.empty(1)
        CarHorizon(c).kernel(x0, v, u, CarHorizon(c).params, CarHorizon(c).new_memo(), r)
        out[name] = r[0]
    assert out["full"] == -np.inf and np.isfinite(out["open_top"])


@pytest.mark.parametrize("u0, expected", [("zeros", 0.0), ("push", 4.0), ("constant", -4.0)])
def test_fixed_first_horizon_starts(u0, expected):
    cfg = load_config("hard")
    cfg = replace(cfg, planner=replace(cfg.planner, u0=u0, u0_value=-7.5))   # clipped to the box
    u = initial_controls(cfg, np.random.default_rng(0), evaluator=None)
    assert u.shape == (20, 1) and np.all(u == expected)


def test_success_needs_the_holding_to_be_tested():
    cfg = load_config("hard")
    cfg = replace(cfg, experiment=replace(cfg.experiment, steps=30, hold_s=2.0))
    states = np.zeros((31, 2))
    states[:, 0] = -0.5
    states[10:, 0] = 1.0                      # enters at 1.0 s, holds 2.0 s to the end: success
    assert closed_loop_metrics(cfg, states) == {"time_to_goal_s": 1.0, "success": True,
                                                "trapped_in_valley": False}
    late = states.copy()
    late[:, 0] = -0.5
    late[12:, 0] = 1.0                        # enters at 1.2 s: only 1.8 s left
    assert closed_loop_metrics(cfg, late)["success"] is False
    left = states.copy()
    left[20, 0] = 0.85                        # leaves |z - 1| <= 0.1 once
    assert closed_loop_metrics(cfg, left)["success"] is False
    valley = np.full((31, 2), -0.4)
    assert closed_loop_metrics(cfg, valley) == {"time_to_goal_s": None, "success": False,
                                                "trapped_in_valley": True}
