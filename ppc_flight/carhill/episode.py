"""One seeded car-up-the-hill run: the closed loop of PPC on the true (stochastic) car, and SAME on
the deterministic first-horizon problem for the comparison with the DP optimum.

Random streams: ``SeedSequence(seed)`` spawns (plant, controller, deterministic planner), so a
seed gives the same run whatever else runs beside it (any number of worker processes).
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import replace

import numpy as np

from ppc_flight.carhill.config import CarHillConfig
from ppc_flight.carhill.plant import CarPlant
from ppc_flight.carhill.problem import CarHorizon, CarModel, setting
from ppc_flight.core import (ClosedLoop, Controller, FilterState, RecedingHorizonController,
                             Replicates, SamePlanner)
from ppc_flight.core.episode import run_episode as run_closed_loop_episode

TRACE_STRIDE = 25  # Figure 2 traces are stored every TRACE_STRIDE iterations


class _PointMass:
    """The known start state as a (degenerate) predictive distribution."""

    def __init__(self, x: np.ndarray):
        self.x = x

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.repeat(self.x[None], n, axis=0)


def _nominal(cfg: CarHillConfig) -> CarHillConfig:
    """The non-stochastic problem of DP: nominal friction (the start state is taken as known)."""
    return replace(cfg, model=replace(cfg.model, friction_std=0.0))


def _plan_nominal(cfg: CarHillConfig, same, u_init: np.ndarray, rho: np.ndarray,
                  rng: np.random.Generator, evaluator):
    """SAME with settings ``same`` on the nominal problem from the known start; the plan
    ``(N, 1)`` and its nominal log-reward."""
    det = _nominal(cfg)
    model, problem = CarModel(det), CarHorizon(det)
    x = np.asarray(cfg.model.start, dtype=float)
    planner = SamePlanner(problem, model, same, evaluator, rho)
    point = FilterState(x[None], np.ones(1), 0.0, 1.0)
    state, _ = planner.run(u_init, Replicates(point, _PointMass(x)), x, rng)
    return state.u, problem.deterministic_log_reward(x, state.u)


def initial_controls(cfg: CarHillConfig, rng: np.random.Generator, evaluator) -> np.ndarray:
    """The first horizon's start u^[0] ``(N, 1)`` as ``planner.u0`` says.  ``"restarts"``: from
    each of ``u0_restarts`` uniform random trajectories in the control box, ``u0_restart_iterations``
    iterations of the later-horizon sampler at rho = 1 on the nominal problem; the plan with the
    best nominal log-reward (a DP-free multi-start; its cost belongs to the first horizon)."""
    pl, u_max = cfg.planner, cfg.model.u_max
    shape = (pl.horizon, 1)
    if pl.u0 == "zeros":
        return np.zeros(shape)
    if pl.u0 == "constant":
        return np.full(shape, float(np.clip(pl.u0_value, -u_max, u_max)))
    if pl.u0 == "push":
        return np.full(shape, u_max)
    rho = np.ones(pl.u0_restart_iterations, dtype=np.int64)
    best, best_value = None, -np.inf
    for _ in range(pl.u0_restarts):
        start = rng.uniform(-u_max, u_max, shape)
        u, value = _plan_nominal(cfg, pl.later_same, start, rho, rng, evaluator)
        if best is None or value > best_value:
            best, best_value = u, value
    return best


def deterministic_first_horizon(cfg: CarHillConfig, u_init: np.ndarray, rng: np.random.Generator,
                                evaluator) -> dict:
    """SAME (first-horizon schedule) on the non-stochastic problem of DP (nominal friction, the
    start state known) from ``u_init``.  Returns the plan, its log-reward and the wall time."""
    t0 = time.perf_counter()
    u, value = _plan_nominal(cfg, cfg.planner.same, u_init, cfg.planner.rho_first(), rng, evaluator)
    return {"u": u[:, 0].tolist(), "log_reward": value, "wall_s": time.perf_counter() - t0}


def in_goal_set(cfg: CarHillConfig, x: np.ndarray) -> bool:
    """Whether the state ``x`` ``(2,)`` lies in the goal set ``|z - z_g| <= goal_z_tol``,
    ``|zdot - zdot_g| <= goal_zdot_tol``."""
    e, g = cfg.experiment, cfg.reward.goal
    return abs(x[0] - g[0]) <= e.goal_z_tol and abs(x[1] - g[1]) <= e.goal_zdot_tol


def closed_loop_metrics(cfg: CarHillConfig, states: np.ndarray) -> dict:
    """Closed-loop success from the true states at the control instants ``(K + 1, 2)``:

    * ``time_to_goal_s``: first entry into the goal set ``|z - z_g| <= goal_z_tol``,
      ``|zdot - zdot_g| <= goal_zdot_tol`` (None if never);
    * ``success``: entered, at least ``hold_s`` of the episode left after the entry, and
      ``|z - z_g| <= stay_z_tol`` at every later instant (an entry too late to test the holding
      does not count);
    * ``trapped_in_valley``: never entered and the episode ends in the valley (z < 0).
    """
    e, dt = cfg.experiment, cfg.model.control_interval_s
    inside = [k for k in range(states.shape[0]) if in_goal_set(cfg, states[k])]
    trapped = bool(not inside and states[-1, 0] < 0.0)
    if not inside:
        return {"time_to_goal_s": None, "success": False, "trapped_in_valley": trapped}
    k0 = inside[0]
    held_s = (states.shape[0] - 1 - k0) * dt
    stays = bool(np.all(np.abs(states[k0:, 0] - cfg.reward.goal[0]) <= e.stay_z_tol))
    return {"time_to_goal_s": k0 * dt, "success": stays and held_s >= e.hold_s - 1e-9,
            "trapped_in_valley": False}


def plan_jitter(decisions: list) -> float | None:
    """Median over k >= 1 of ``|u_k - u*_{k-1}[1]|``: how far each applied control jumps from what
    the previous plan intended for that instant."""
    jumps = [abs(float(d.u[0]) - float(prev.plan.u[1, 0]))
             for prev, d in zip(decisions[:-1], decisions[1:])]
    return float(np.median(jumps)) if jumps else None


def seed_streams(seed: int) -> tuple[np.random.Generator, ...]:
    """The generators of seed ``seed``: (plant, controller, deterministic planner, u0).  Every
    controller run on a seed meets the same plant: friction draws and observation noise."""
    return tuple(np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4))


def run_episode(cfg: CarHillConfig, controller: Controller, plant_rng: np.random.Generator,
                ctrl_rng: np.random.Generator, steps: int | None = None
                ) -> tuple[CarPlant, ClosedLoop]:
    """Any ``controller`` on the true car for ``steps`` control steps (default
    ``experiment.steps``); the plant (its recorded states) and the loop."""
    plant = CarPlant(CarModel(cfg), plant_rng)
    loop = run_closed_loop_episode(controller, plant,
                                   cfg.experiment.steps if steps is None else steps, ctrl_rng)
    return plant, loop


def run_seed(cfg: CarHillConfig, seed: int) -> dict:
    """One closed-loop episode of ``experiment.steps`` control steps plus the deterministic
    first-horizon run; returns the JSON-ready record of ``runs.jsonl``."""
    plant_rng, ctrl_rng, det_rng, u0_rng = seed_streams(seed)
    base = setting(cfg)
    problem = base.problem
    with contextlib.ExitStack() as stack:
        evaluators = cfg.planner.open_evaluators(base.problems, stack)
        t0 = time.perf_counter()
        u0 = initial_controls(cfg, u0_rng, evaluators[0])
        u0_s = time.perf_counter() - t0
        det = deterministic_first_horizon(cfg, u0, det_rng, evaluators[0])
        controller = RecedingHorizonController.ppc(replace(base, u_init=u0), evaluators)
        t_episode = time.perf_counter()
        plant, loop = run_episode(cfg, controller, plant_rng, ctrl_rng)
    episode_s = time.perf_counter() - t_episode - loop.compile_s
    states = np.array(plant.states)
    first = loop.decisions[0]
    step_s = [d.wall_s for d in loop.decisions[1:]]
    d = first.diagnostics
    record = {
        "seed": seed,
        "states": states.tolist(),
        "fine_states": np.array(plant.fine_states).tolist(),
        "controls": [u[0] for u in plant.controls],
        "first_plan_u": first.plan.u[:, 0].tolist(),
        "first_plan_log_reward_det": problem.deterministic_log_reward(cfg.model.start, first.plan.u),
        "det_first_horizon": det,
        "u0": u0[:, 0].tolist(),
        "first_horizon_s": first.wall_s + u0_s,
        "u0_s": u0_s,
        "plan_jitter": plan_jitter(loop.decisions),
        "median_step_ms": float(np.median(step_s) * 1e3) if step_s else None,
        "episode_s": episode_s,
        "compile_s": loop.compile_s,
        "acceptance_control": d.acceptance_control,
        "acceptance_state": d.acceptance_state,
        "acceptance_control_first_last": [float(np.mean(d.accepted_control[d.rho == d.rho[0]])),
                                          float(np.mean(d.accepted_control[d.rho == d.rho[-1]]))],
        "trace_fraction_neg_inf": float(np.mean(np.isneginf(d.log_reward_proposed))),
        "trace_stride": TRACE_STRIDE,
        "trace_log_reward_proposed": d.log_reward_proposed[::TRACE_STRIDE].tolist(),
        "trace_log_reward_chain": d.log_reward_chain[::TRACE_STRIDE].tolist(),
        "trace_rho": d.rho[::TRACE_STRIDE].tolist(),
    }
    record.update(closed_loop_metrics(cfg, states))
    return record
