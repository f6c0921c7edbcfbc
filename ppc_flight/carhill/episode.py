"""One seeded car-up-the-hill run: the closed loop of PPC on the true (stochastic) car, and SAME on
the deterministic first-horizon problem for the comparison with the DP optimum.

Random streams: ``SeedSequence(seed)`` spawns (plant, controller, deterministic planner), so a
seed gives the same run whatever else runs beside it (any number of worker processes).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ppc_flight.carhill.config import CarHillConfig
from ppc_flight.carhill.plant import CarPlant
from ppc_flight.carhill.problem import CarHorizon, CarModel
from ppc_flight.core import FilterState, RecedingHorizonController, SamePlanner, run_closed_loop

TRACE_STRIDE = 25  # Figure 2 traces are stored every TRACE_STRIDE iterations


class _PointMass:
    """The known start state as a (degenerate) predictive distribution."""

    def __init__(self, x: np.ndarray):
        self.x = x

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.repeat(self.x[None], n, axis=0)


def deterministic_first_horizon(cfg: CarHillConfig, rng: np.random.Generator, evaluator=None) -> dict:
    """SAME (first-horizon schedule) on the non-stochastic problem of DP: nominal friction, the
    start state known.  Returns the plan, its log-reward and the wall time."""
    det = replace(cfg, model=replace(cfg.model, friction_std=0.0))
    model, problem = CarModel(det), CarHorizon(det)
    x = np.asarray(cfg.model.start, dtype=float)
    own = evaluator is None
    evaluator = det.planner.make_evaluator(problem) if own else evaluator
    try:
        planner = SamePlanner(problem, model, det.planner.same, evaluator)
        rho = det.planner.rho_first()
        t0 = time.perf_counter()
        state, _ = planner.plan(np.zeros((problem.horizon, 1)), x, _PointMass(x),
                                FilterState(x[None], np.ones(1), 0.0, 1.0), rho, rng)
        wall = time.perf_counter() - t0
    finally:
        if own:
            evaluator.close()
    return {"u": state.u[:, 0].tolist(), "log_reward": problem.deterministic_log_reward(x, state.u),
            "wall_s": wall}


def _in_goal(cfg: CarHillConfig, x: np.ndarray) -> bool:
    e, g = cfg.experiment, cfg.reward.goal
    return abs(x[0] - g[0]) <= e.goal_z_tol and abs(x[1] - g[1]) <= e.goal_zdot_tol


def closed_loop_metrics(cfg: CarHillConfig, states: np.ndarray) -> dict:
    """Time of first entry into the goal set (control instants) and success: entered, and
    ``|z - z_goal| <= stay_z_tol`` at every later instant.  ``states`` is ``(K + 1, 2)``."""
    dt = cfg.model.control_interval_s
    inside = [k for k in range(states.shape[0]) if _in_goal(cfg, states[k])]
    if not inside:
        return {"time_to_goal_s": None, "success": False}
    k0 = inside[0]
    stays = bool(np.all(np.abs(states[k0:, 0] - cfg.reward.goal[0]) <= cfg.experiment.stay_z_tol))
    return {"time_to_goal_s": k0 * dt, "success": stays}


def run_seed(cfg: CarHillConfig, seed: int) -> dict:
    """One closed-loop episode of ``experiment.steps`` control steps plus the deterministic
    first-horizon run; returns the JSON-ready record of ``runs.jsonl``."""
    plant_rng, ctrl_rng, det_rng = (np.random.default_rng(s)
                                    for s in np.random.SeedSequence(seed).spawn(3))
    model, problem = CarModel(cfg), CarHorizon(cfg)
    pl = cfg.planner
    with pl.make_evaluator(problem) as evaluator:
        det = deterministic_first_horizon(cfg, det_rng, evaluator)
        controller = RecedingHorizonController.from_config(pl, model, problem, evaluator,
                                                           np.zeros((pl.horizon, 1)))
        plant = CarPlant(model, plant_rng)
        t_episode = time.perf_counter()
        loop = run_closed_loop(controller, plant, cfg.experiment.steps, ctrl_rng)
    episode_s = time.perf_counter() - t_episode - loop.compile_s
    states = np.array(plant.states)
    first = loop.decisions[0]
    step_s = [d.wall_s for d in loop.decisions[1:]]
    d = first.diagnostics
    record = {
        "seed": seed,
        "states": states.tolist(),
        "fine_states": np.array(plant.fine_states).tolist(),
        "controls": plant.controls,
        "first_plan_u": first.plan.u[:, 0].tolist(),
        "first_plan_log_reward_det": problem.deterministic_log_reward(cfg.model.start, first.plan.u),
        "det_first_horizon": det,
        "first_horizon_s": first.wall_s,
        "median_step_ms": float(np.median(step_s) * 1e3) if step_s else None,
        "episode_s": episode_s,
        "compile_s": loop.compile_s,
        "acceptance_control": d.acceptance_control,
        "acceptance_state": d.acceptance_state,
        "acceptance_control_first_last": [float(np.mean(d.accepted_control[d.rho == d.rho[0]])),
                                          float(np.mean(d.accepted_control[d.rho == d.rho[-1]]))],
        "trace_stride": TRACE_STRIDE,
        "trace_log_reward_proposed": d.log_reward_proposed[::TRACE_STRIDE].tolist(),
        "trace_log_reward_chain": d.log_reward_chain[::TRACE_STRIDE].tolist(),
        "trace_rho": d.rho[::TRACE_STRIDE].tolist(),
    }
    record.update(closed_loop_metrics(cfg, states))
    return record
