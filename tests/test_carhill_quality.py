"""Closed-loop quality of the shipped hard configuration (STYLE 8): a planner regression fails here.

Seeds 0-5 with the full shipped settings (60 steps = 6 s).  Thresholds from the measured baseline
(`experiments/carhill_reproduce.py`, README): over 50 seeds every episode reaches the goal set,
holds it for the tested 2 s and plans its first horizon within 5 % of the DP optimum, so here all
six must reach it and plan near the optimum, and at least 5 of the 6 must hold it.  (With the
later horizons' earlier block-only proposal 3 of these 6 held: this test fails on it.)
"""

from __future__ import annotations

import pytest

from ppc_flight.carhill import dp
from ppc_flight.carhill.config import load_config
from ppc_flight.carhill.episode import run_seed

SEEDS = range(6)


@pytest.fixture(scope="module")
def episodes():
    cfg = load_config("hard")
    optimum = dp.horizon_optimum(cfg, cells=(200, 200), levels=41).value
    return cfg, optimum, [run_seed(cfg, s) for s in SEEDS]


def test_every_episode_reaches_the_goal_and_plans_near_the_dp_optimum(episodes):
    cfg, optimum, records = episodes
    assert all(r["time_to_goal_s"] is not None for r in records)
    tol = cfg.experiment.optimal_rel_tol
    assert all(r["first_plan_log_reward_det"] >= optimum - tol * abs(optimum) for r in records)


def test_enough_episodes_hold_the_goal(episodes):
    _, _, records = episodes
    assert sum(r["success"] for r in records) >= 5
