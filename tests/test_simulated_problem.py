"""What the harness builds for a simulated problem: the episode of the registry's contract from
the problem's setting, steps and outcome (:mod:`ppc_flight.harness.simulated`), named after the
entry it is registered with, and the horizon's optional models given as functions of its
numbers (:class:`~ppc_flight.core.system.KernelHorizon`)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np

from ppc_flight.core import GaussianNoise, KernelHorizon, RecedingHorizonController, StepLog
from ppc_flight.pendulum.config import load_config
from ppc_flight.pendulum.problem import PROBLEM, PendulumParams, log_reward

CFG = load_config()
SMALL = replace(CFG, planner=replace(CFG.planner, iterations_first=100, iterations_later=20))


def ppc(setting, stack):
    return RecedingHorizonController.ppc(setting, setting.planner.open_evaluators(
        setting.problems, stack))


def test_the_episode_is_the_contracts_record_logged_under_the_entrys_name(tmp_path):
    twice = replace(PROBLEM, name="twice")
    assert PROBLEM.resumable and (PROBLEM.episode.name, twice.episode.name) == ("pendulum", "twice")
    record = twice.episode(SMALL, ppc, 5, steps=3, log=StepLog(tmp_path / "log"))
    assert list(record)[:7] == ["seed", "status", "step_ms", "rollouts", "compile_s", "states",
                                "controls"]
    assert record["seed"] == 5 and record["status"] == "ok"
    assert len(record["step_ms"]) == len(record["rollouts"]) == 3
    assert np.shape(record["states"]) == (4, 2) and np.shape(record["controls"]) == (3, 1)
    assert {"cost", "success", "time_to_upright_s"} <= set(record)
    header = json.loads((tmp_path / "log" / "steps.jsonl").read_text().splitlines()[0])
    assert header["fingerprint"]["problem"] == "twice" and header["fingerprint"]["steps"] == 3
    assert header["fingerprint"]["config"]["model"]["dt_s"] == CFG.model.dt_s


def test_the_horizon_offers_the_stagewise_model_it_is_given():
    p = PendulumParams.of(CFG)
    noise = GaussianNoise((0.0, 0.0), (0.0, 0.0))

    def stages(params):
        return ("stages of", params)
    bare = KernelHorizon(log_reward, p, horizon=4, nx=2, u_low=(-2.0,), u_high=(2.0,),
                         disturbance=noise)
    offered = KernelHorizon(log_reward, p, horizon=4, nx=2, u_low=(-2.0,), u_high=(2.0,),
                            disturbance=noise, stagewise=stages)
    assert not hasattr(bare, "stagewise") and not hasattr(offered, "symbolic")
    assert offered.stagewise() == ("stages of", p)
