"""Closed-loop quality of the shipped configurations that hold the goal, ``hard`` and
``paper-open`` (STYLE 8): a planner regression fails here.

Seeds 0-5 with the full shipped settings (60 steps = 6 s).  Thresholds from the measured baseline
(`experiments/carhill_reproduce.py`): over 50 seeds every episode of either configuration
reaches the goal set and holds it for the tested 2 s, so here all six must reach it and at least 5
of the 6 must hold it; and either plans (nearly) every first horizon within 5 % of the DP optimum
of its first-horizon problem, so here all six must.  Checked to fail: ``hard`` with its earlier
block-only later proposal (3 of these 6 held); ``paper-open`` with its later horizons cut to 20
iterations, with the state box's top not open, or with the later horizons' Q not scaled
(``q_scale_later`` ignored), and its first plans with the later horizons' 100 Q in the first
horizon as well.
"""

from __future__ import annotations

import functools

import pytest

from ppc_flight.carhill import dp
from ppc_flight.carhill.config import load_config
from ppc_flight.carhill.episode import run_seed

#: long end-to-end runs: the slow tier (python -m pytest -m slow)
pytestmark = pytest.mark.slow

SEEDS = range(6)


@functools.cache
def episodes(name: str):
    """The shipped configuration ``name`` and seeds 0-5's records."""
    cfg = load_config(name)
    return cfg, [run_seed(cfg, s) for s in SEEDS]


@pytest.mark.parametrize("name", ["hard", "paper-open"])
def test_every_episode_reaches_the_goal(name):
    _, records = episodes(name)
    assert all(r["time_to_goal_s"] is not None for r in records)


@pytest.mark.parametrize("name", ["hard", "paper-open"])
def test_every_first_horizon_is_planned_near_the_dp_optimum(name):
    cfg, records = episodes(name)
    optimum = dp.horizon_optimum(cfg, cells=(200, 200), levels=41).value
    tol = cfg.experiment.optimal_rel_tol
    assert all(r["first_plan_log_reward_det"] >= optimum - tol * abs(optimum) for r in records)


@pytest.mark.parametrize("name", ["hard", "paper-open"])
def test_enough_episodes_hold_the_goal(name):
    _, records = episodes(name)
    assert sum(r["success"] for r in records) >= 5
