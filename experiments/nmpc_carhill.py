"""Gradient NMPC (CasADi + IPOPT) on the car up the hill: the first-horizon plan against the DP
optimum, the basins of the initial guesses, and closed-loop episodes with the solve time per
control step (the numbers of the carhill guide's NMPC baseline).

    python experiments/nmpc_carhill.py --seeds 10 --out runs/nmpc-carhill

The closed loop is the true car (:class:`~ppc_flight.carhill.plant.CarPlant`, the same seeds'
friction and observation draws as ``ppc-flight carhill``); NMPC plans from the observation taken as
the state (a one-particle posterior: the observation noise is 0.01 m / 0.001 m/s), warm started by
shifting its previous plan and appending zero (PPC's ``warm_start = "zero"``).  The
particle-filtered comparison is ``ppc-flight compare``'s.  Writes ``OUT/nmpc_carhill.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ppc_flight.baselines.nmpc import NMPCConfig, NMPCPlanner
from ppc_flight.carhill import dp
from ppc_flight.carhill.config import load_config
from ppc_flight.carhill.episode import closed_loop_metrics
from ppc_flight.carhill.plant import CarPlant
from ppc_flight.carhill.problem import CarHorizon, CarModel
from ppc_flight.core.filter import FilterState
from ppc_flight.core.planner import Replicates
from ppc_flight.core.warmstart import shift_append_zero
from ppc_flight.util.io import write_json_atomic


def point_replicates(y: np.ndarray) -> Replicates:
    """The observation ``y`` ``(2,)`` as a one-particle posterior (the replicates' start)."""
    point = FilterState(np.asarray(y, float)[None], np.ones(1), 0.0, 1.0)
    return Replicates(point, None)


def episode(cfg, planner: NMPCPlanner, seed: int, steps: int | None = None) -> dict:
    """One closed-loop episode on the true car; returns the states, controls, per-step solve
    times [s] and the closed-loop metrics of ``ppc-flight carhill``."""
    rng = np.random.default_rng(seed)
    plant, plan_rng = CarPlant(CarModel(cfg), rng), np.random.default_rng([seed, 1])
    u = np.zeros((cfg.planner.horizon, 1))
    solve_s, feasible = [], []
    for _ in range(cfg.experiment.steps if steps is None else steps):
        y = plant.observe()
        res = planner.plan(u, point_replicates(y), y, plan_rng)
        solve_s.append(res.info["solve_s"])
        feasible.append(res.info["feasible"])
        plant.apply(res.u[0])
        u = shift_append_zero(res.u)
    states = np.array(plant.states)
    return {"seed": seed, "states": states.tolist(), "controls": [u[0] for u in plant.controls],
            "solve_s": solve_s, "infeasible_steps": int(np.sum(~np.array(feasible))),
            **closed_loop_metrics(cfg, states)}


def first_horizon(cfg, planner: NMPCPlanner, dp_value: float) -> dict:
    """The deterministic first-horizon plan from each constant guess and 20 uniform ones."""
    prob, x0 = planner.problem, np.asarray(cfg.model.start, float)
    post, um, n = point_replicates(x0), cfg.model.u_max, cfg.planner.horizon
    rows = []
    rng = np.random.default_rng(0)
    guesses = [("constant", c, np.full((n, 1), c)) for c in np.linspace(-um, um, 17)]
    guesses += [("uniform", k, rng.uniform(-um, um, (n, 1))) for k in range(20)]
    for kind, label, g in guesses:
        res = planner.plan(g, post, x0, rng)
        lr = prob.deterministic_log_reward(x0, res.u)
        rows.append({"guess": kind, "label": float(label), "log_reward": lr,
                     "rel_to_dp": (lr - dp_value) / abs(dp_value), "iterations": res.evaluations,
                     "solve_s": res.info["solve_s"]})
    return {"dp_log_reward": dp_value, "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--configs", default="paper,hard")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--out", type=Path, default=Path("runs/nmpc-carhill"))
    args = ap.parse_args()
    out = {}
    for name in args.configs.split(","):
        cfg = load_config(name)
        planner = NMPCPlanner(CarHorizon(cfg), NMPCConfig())
        opt = dp.horizon_optimum(cfg, cells=cfg.experiment.dp_lattice[:2],
                                 levels=cfg.experiment.dp_lattice[2]).value
        fh = first_horizon(cfg, planner, opt)
        eps = [episode(cfg, planner, s) for s in range(args.seeds)]
        t = np.concatenate([e["solve_s"] for e in eps]) * 1e3
        ttg = [e["time_to_goal_s"] for e in eps if e["time_to_goal_s"] is not None]
        summary = {"dp_log_reward": opt,
                   "first_plan_from_zeros": next(r for r in fh["rows"] if r["guess"] == "constant"
                                                 and r["label"] == 0.0)["log_reward"],
                   "greedy_guesses": [r["label"] for r in fh["rows"] if r["rel_to_dp"] < -0.05],
                   "step_ms_median": float(np.median(t)),
                   "step_ms_p95": float(np.percentile(t, 95)),
                   "step_ms_max": float(t.max()),
                   "reached_goal_rate": len(ttg) / len(eps),
                   "success_rate": float(np.mean([e["success"] for e in eps])),
                   "median_time_to_goal_s": float(np.median(ttg)) if ttg else None,
                   "infeasible_steps": int(sum(e["infeasible_steps"] for e in eps))}
        out[name] = {"summary": summary, "first_horizon": fh, "episodes": eps}
        print(name, json.dumps(summary))
    args.out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(args.out / "nmpc_carhill.json", out)


if __name__ == "__main__":
    main()
