"""Car-hill readings: the paper's sampler as written, the first-horizon start u0, the box."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ppc_flight.carhill import dynamics
from ppc_flight.carhill.config import NAMED, load_config, with_overrides
from ppc_flight.carhill.episode import closed_loop_metrics, initial_controls
from ppc_flight.carhill.problem import CarHorizon


def test_paper_sampler_is_algorithms_1_to_3_as_written():
    for name in NAMED:
        cfg = with_overrides(load_config(name), sampler="paper")
        for same in (cfg.planner.same, cfg.planner.later_same):
            assert (same.sampler, same.proposal, same.step_scaling, same.estimate,
                    same.control_box) == ("paper", "all", "constant", "last", "reject")


def test_paper_open_is_the_paper_car_with_the_open_top_the_sharper_q_and_the_papers_sampler():
    paper, open_ = load_config("paper"), load_config("paper-open")
    assert open_.model == paper.model and open_.experiment == paper.experiment
    assert open_.reward == replace(paper.reward, box="open_top", q=(100.0, 1.0))
    exact = with_overrides(paper, sampler="paper").planner
    assert open_.planner.u0 == "zeros"
    for same, as_written in ((open_.planner.same, exact.same),
                             (open_.planner.same_later, exact.same_later)):
        fields = ("sampler", "proposal", "step_scaling", "estimate", "control_box")
        assert [getattr(same, f) for f in fields] == [getattr(as_written, f) for f in fields]
    assert (open_.planner.same.step_size, open_.planner.same_later.step_size) == ((0.1,), (0.25,))
    assert replace(open_.planner, same=paper.planner.same,
                   same_later=paper.planner.same_later) == paper.planner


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
