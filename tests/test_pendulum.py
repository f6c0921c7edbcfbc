"""The pendulum swing-up: its kernels are gym's Pendulum-v1 step (an independent numpy port), its
CasADi model equals the kernel, the success test is exact on hand-made trajectories, PPC swings up
and holds the pendulum, and an episode killed mid-way resumes bit-identically."""

from __future__ import annotations

import json

import math
from dataclasses import replace

import numpy as np
import pytest

from ppc_flight.core.model import check_problem, log_reward
from ppc_flight.core.step_log import StepLog
from ppc_flight.harness.experiment import Experiment, StepBudget
from ppc_flight.pendulum.config import load_config
from ppc_flight.pendulum.problem import PendulumParams, setting, swing_up, transition, wrap

CFG = load_config()


def gym_step(th, thd, u, dt=0.05, g=10.0, m=1.0, length=1.0, max_speed=8.0):
    """gym's ``PendulumEnv.step`` (classic_control/pendulum.py), its state update alone."""
    newthdot = thd + (3 * g / (2 * length) * np.sin(th) + 3.0 / (m * length ** 2) * u) * dt
    newthdot = np.clip(newthdot, -max_speed, max_speed)
    return th + newthdot * dt, newthdot


def gym_cost(th, thd, u):
    """gym's cost: ``angle_normalize(th)^2 + 0.1 thd^2 + 0.001 u^2``."""
    return ((th + np.pi) % (2 * np.pi) - np.pi) ** 2 + 0.1 * thd ** 2 + 0.001 * u ** 2


def test_the_kernels_are_gyms_pendulum():
    rng = np.random.default_rng(0)
    x0 = np.column_stack([rng.uniform(-4, 4, 30), rng.uniform(-9, 9, 30)])
    u = rng.uniform(-2, 2, (CFG.planner.horizon, 1))
    v = 0.01 * rng.standard_normal((30, CFG.planner.horizon, 2))
    problem = setting(CFG).problem
    got = log_reward(problem, x0, v, u)
    for b in range(30):
        th, thd, total = x0[b, 0], x0[b, 1], 0.0
        for t in range(u.shape[0]):
            th, thd = gym_step(th, thd, u[t, 0])
            th, thd = th + v[b, t, 0], thd + v[b, t, 1]
            total -= CFG.reward.scale * gym_cost(th, thd, u[t, 0])
        assert got[b] == pytest.approx(total, rel=1e-12, abs=1e-9)
    out = np.empty_like(x0)
    transition(x0, np.full((30, 1), 1.5), v[:, 0], PendulumParams.of(CFG), out)
    want = np.array([gym_step(th, thd, 1.5) for th, thd in x0]) + v[:, 0]
    np.testing.assert_allclose(out, want, rtol=1e-14, atol=1e-14)
    assert wrap(math.pi) == -math.pi and wrap(-math.pi) == -math.pi and wrap(0.5) == 0.5
    check_problem(problem)


def test_the_casadi_model_is_the_kernel():
    pytest.importorskip("casadi")
    from ppc_flight.baselines.nmpc import NMPCConfig, NMPCPlanner

    problem = setting(CFG).problem
    planner = NMPCPlanner(problem, NMPCConfig())
    rng = np.random.default_rng(1)
    for _ in range(10):
        x0 = np.array([rng.uniform(-4, 4), rng.uniform(-8, 8)])
        u = rng.uniform(-2, 2, (problem.horizon, 1))
        v = np.zeros((1, problem.horizon, 2))
        assert planner.cost(x0, u) == pytest.approx(-log_reward(problem, x0[None], v, u)[0],
                                                    rel=1e-12)


def _states(angles, rates):
    return np.column_stack([angles, rates])


@pytest.mark.parametrize("angles, rates, want", [
    # hanging down throughout: never upright
    ([math.pi] * 161, [0.0] * 161, (None, False)),
    # upright at step 40 (2 s) and held to the end (6 s left)
    ([math.pi] * 40 + [0.05] * 121, [0.0] * 161, (2.0, True)),
    # entered at 2 s but the rate is too high there: upright only at 2.05 s
    ([math.pi] * 40 + [0.05] * 121, [0.0] * 40 + [0.8] + [0.0] * 120, (2.05, True)),
    # entered, then leaves the holding band (0.25 > 0.2)
    ([math.pi] * 40 + [0.05] * 60 + [0.25] + [0.05] * 60, [0.0] * 161, (2.0, False)),
    # entered with 1.95 s left: too late to test the holding
    ([math.pi] * 121 + [0.0] * 40, [0.0] * 161, (6.05, False)),
    # entered with exactly 2 s left: counts
    ([math.pi] * 120 + [0.0] * 41, [0.0] * 161, (6.0, True)),
    # an angle of 2 pi + 0.05 is upright (the angle is wrapped)
    ([math.pi] * 40 + [2 * math.pi + 0.05] * 121, [0.0] * 161, (2.0, True)),
])
def test_success_test_on_hand_made_trajectories(angles, rates, want):
    got = swing_up(CFG, _states(angles, rates))
    assert (got["time_to_upright_s"], got["success"]) == pytest.approx(want)


@pytest.mark.slow
def test_ppc_swings_up_and_holds_on_two_seeds():
    """PPC as shipped (measured: seeds 100-113 all held; the compare guide has the targets)."""
    experiment = Experiment("pendulum", CFG)
    for seed in (0, 1):
        record = experiment.episode("ppc", None, seed)
        assert record["success"] and record["status"] == "ok", (seed, record["time_to_upright_s"])
        assert record["time_to_upright_s"] < 5.0


def test_an_episode_killed_mid_way_resumes_bit_identically(tmp_path):
    """Per-step streams and the step log: an episode cut after 7 logged steps (its log truncated
    as a kill leaves it) and run again replays them and gives the uninterrupted record."""
    cfg = replace(CFG, planner=replace(CFG.planner, iterations_first=200, iterations_later=30),
                  episode=replace(CFG.episode, steps=12))
    experiment = Experiment("pendulum", cfg)
    whole = experiment.episode("ppc", None, 3, log=StepLog(tmp_path / "whole"))
    lines = (tmp_path / "whole" / "steps.jsonl").read_text().splitlines(keepends=True)
    assert len(lines) == 1 + 12 + 1                          # header, 12 steps, end
    (tmp_path / "cut").mkdir()
    (tmp_path / "cut" / "steps.jsonl").write_text("".join(lines[:8]) + lines[8][:25])
    resumed = experiment.episode("ppc", None, 3, log=StepLog(tmp_path / "cut"))
    timing = ("step_ms", "compile_s", "step_cpu_ms", "load")
    assert {k: v for k, v in resumed.items() if k not in timing} == \
        {k: v for k, v in whole.items() if k not in timing}
    assert resumed["step_ms"][:7] == whole["step_ms"][:7]    # replayed steps keep their times
    assert resumed["step_cpu_ms"][:7] == whole["step_cpu_ms"][:7]
    with pytest.raises(Exception, match="logs another episode"):
        Experiment("pendulum", replace(cfg, name="other")).episode(
            "ppc", None, 3, log=StepLog(tmp_path / "cut"))


def test_an_episode_planned_against_deadlines_replays_and_resumes_bit_identically(tmp_path):
    """Every step against a 3 ms deadline: the work each step did depends on the clock, and is
    logged; the same episode run again with that work is bit-identical, and an episode cut after
    7 logged steps resumes with those steps unchanged."""
    cfg = replace(CFG, episode=replace(CFG.episode, steps=12))
    experiment = Experiment("pendulum", cfg)
    deadline = StepBudget(deadline_ms=3.0)
    whole = experiment.episode("ppc", 40, 3, log=StepLog(tmp_path / "whole"), budget=deadline)
    again = experiment.episode("ppc", 40, 3, budget=StepBudget(work=tuple(
        tuple(w) for w in whole["work"])))
    for key in ("states", "controls", "work", "rollouts", "cost"):
        assert again[key] == whole[key], key
    lines = (tmp_path / "whole" / "steps.jsonl").read_text().splitlines(keepends=True)
    logged = [json.loads(line)["work"] for line in lines[1:13]]
    assert logged == whole["work"]
    (tmp_path / "cut").mkdir()
    (tmp_path / "cut" / "steps.jsonl").write_text("".join(lines[:8]) + lines[8][:25])
    resumed = experiment.episode("ppc", 40, 3, log=StepLog(tmp_path / "cut"), budget=deadline)
    kept = (tmp_path / "cut" / "steps.jsonl").read_text().splitlines(keepends=True)
    assert kept[:8] == lines[:8]
    assert resumed["states"][:8] == whole["states"][:8]
    assert resumed["controls"][:7] == whole["controls"][:7]
    assert resumed["work"][:7] == whole["work"][:7] and len(resumed["work"]) == 12
