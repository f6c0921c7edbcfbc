"""Car up the hill for ``ppc-flight compare``: every controller on the true car, the same seeds.

Each episode is :func:`ppc_flight.carhill.episode.run_episode` on the streams of
:func:`~ppc_flight.carhill.episode.seed_streams` (the plant's friction draws and observation noise
are the seed's, whichever controller runs), so PPC in a comparison meets exactly the car that
``ppc-flight carhill`` meets.  All controllers start the first horizon from all-zero controls.

Metrics of one episode (true states at the control instants ``x_k``, k = 0..K):

* ``success``, ``time_to_goal_s``, ``trapped_in_valley``: as ``ppc-flight carhill``
  (:func:`~ppc_flight.carhill.episode.closed_loop_metrics`);
* ``cost``: the closed-loop cost ``(1/K) sum_{k=1..K} e_k' Q e_k``, ``e_k = x_k - goal``: minus the
  mean per-step log-reward (21) of the true states;
* ``violations``: the control intervals in which the true car left the state box
  (``model.z_bounds`` x ``model.zdot_bounds``) at any Euler step.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np

from ppc_flight.baselines.registry import Setting, build_controller
from ppc_flight.carhill.config import CarHillConfig
from ppc_flight.carhill.episode import closed_loop_metrics, run_episode, seed_streams
from ppc_flight.carhill.experiment import wilson_interval
from ppc_flight.carhill.problem import CarModel, horizon_problems

#: the seed of the budget calibration's short episodes (no comparison uses it)
CALIBRATION_SEED = 1_000_003


def setting(cfg: CarHillConfig) -> Setting:
    """Car-hill as every controller sees it (the later horizons' reward as PPC's,
    ``reward.q_scale_later``); the baselines explore with std ``u_max / 2``."""
    first, later = horizon_problems(cfg)
    return Setting("carhill", CarModel(cfg), first, cfg.planner,
                   np.zeros((cfg.planner.horizon, 1)), (0.5 * cfg.model.u_max,),
                   later_problem=later)


def closed_loop_cost(cfg: CarHillConfig, states: np.ndarray) -> float:
    """``(1/K) sum_{k>=1} e_k' Q e_k`` of the true states ``(K + 1, 2)`` (module docstring)."""
    e = states[1:] - np.asarray(cfg.reward.goal)
    return float(np.mean(e * e @ np.asarray(cfg.reward.q)))


def box_violations(cfg: CarHillConfig, fine_states: np.ndarray) -> int:
    """Control intervals with an Euler step outside the state box; ``fine_states``
    ``(1 + K substeps, 2)``."""
    m = cfg.model
    x = fine_states[1:].reshape(-1, m.substeps, 2)
    out = ((x[..., 0] < m.z_bounds[0]) | (x[..., 0] > m.z_bounds[1])
           | (x[..., 1] < m.zdot_bounds[0]) | (x[..., 1] > m.zdot_bounds[1]))
    return int(out.any(axis=1).sum())


@dataclass(frozen=True)
class CarHillComparison:
    """The car-hill adapter of :mod:`ppc_flight.baselines.comparison` (picklable)."""

    cfg: CarHillConfig
    problem_name: str = "carhill"

    def episode(self, name: str, units: int | None, seed: int, steps: int | None = None) -> dict:
        """Controller ``name`` with ``units`` of its knob on seed ``seed`` (None: PPC as the
        config says): the JSON record."""
        plant_rng, ctrl_rng, _, _ = seed_streams(seed)
        with contextlib.ExitStack() as stack:
            controller = build_controller(name, setting(self.cfg), units, stack)
            plant, loop = run_episode(self.cfg, controller, plant_rng, ctrl_rng, steps)
        states = np.array(plant.states)
        record = {"seed": seed, "status": loop.status,
                  "step_ms": [d.wall_s * 1e3 for d in loop.decisions],
                  "compile_s": loop.compile_s, "states": states.tolist(),
                  "controls": plant.controls,
                  "cost": closed_loop_cost(self.cfg, states),
                  "violations": box_violations(self.cfg, np.array(plant.fine_states))}
        record.update(closed_loop_metrics(self.cfg, states))
        return record

    def measure(self, name: str, units: int) -> float:
        """Median wall time (s) of the later steps of a 5-step episode on the calibration seed."""
        return float(np.median(self.episode(name, units, CALIBRATION_SEED, 5)["step_ms"][1:])) / 1e3

    def metrics(self, records: list[dict]) -> dict:
        """The problem's aggregate of one controller and budget."""
        n, wins = len(records), sum(bool(r["success"]) for r in records)
        times = [r["time_to_goal_s"] for r in records if r["time_to_goal_s"] is not None]
        return {"success_rate": wins / n if n else None, "success_rate_ci95": wilson_interval(wins, n),
                "reached_goal_rate": len(times) / n if n else None,
                "median_time_to_goal_s": float(np.median(times)) if times else None,
                "mean_cost": float(np.mean([r["cost"] for r in records])) if n else None,
                "mean_violations": float(np.mean([r["violations"] for r in records])) if n else None,
                "trapped_in_valley_rate": float(np.mean([r["trapped_in_valley"] for r in records]))
                if n else None}

    #: (column title, metrics key, format) of compare.md
    columns = (("success (95 % CI)", "success_rate", "ci"), ("reached", "reached_goal_rate", ".2f"),
               ("median time to goal s", "median_time_to_goal_s", ".1f"),
               ("mean cost", "mean_cost", ".3g"), ("violations/episode", "mean_violations", ".2f"))
    quality_key = "success_rate"          # what compare.png plots
    quality_label = "closed-loop success rate"
