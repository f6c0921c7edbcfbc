"""The receding-horizon optimum of a car configuration's reward on the noise-free car: how soon any
planner of that reward can reach the goal (the time-to-goal evidence of the carhill guide).

    python experiments/carhill_dp_receding.py --configs hard paper-open --out runs/dp-receding

At every control instant k the DP global optimum of the horizon problem (:func:`ppc_flight.carhill.dp.horizon_optimum`:
the first horizon's reward at k = 0, the later horizons' (``reward.q_scale_later``) after) is
planned from the true state, and its first control is applied to the car with the nominal friction
and no noise, until the car enters the goal set.  No planner of that reward, PPC's included, plans
a better horizon, so on the noise-free car this time to goal is the reward's own, against the DP
minimum time into the goal set (:func:`~ppc_flight.carhill.dp.minimum_time`, on the same lattice).
Writes ``OUT/dp_receding_<config>.json`` after each configuration (a finished one is kept when the
command is run again with the same lattice).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ppc_flight.carhill import dp, dynamics
from ppc_flight.carhill.config import load_config
from ppc_flight.carhill.episode import closed_loop_metrics, in_goal_set
from ppc_flight.errors import ConfigError
from ppc_flight.util.io import write_json_atomic


def receding_horizon(cfg, cells: tuple[int, int], levels: int, max_steps: int) -> dict:
    """The receding-horizon DP controller from the start until the goal set (at most
    ``max_steps`` control instants): its states ``(k + 1, 2)``, controls, time to goal [s]."""
    plant = dynamics.pack_params(cfg.model, cfg.reward, cfg.model.plant_bounds)
    later = cfg.later_horizons()
    x = np.asarray(cfg.model.start, dtype=float)
    states, controls = [x], []
    for k in tqdm(range(max_steps), desc=f"dp-receding[{cfg.name}]", file=sys.stderr):
        plan = dp.horizon_optimum(cfg if k == 0 else later, x, cells=cells, levels=levels)
        u = float(plan.u[0, 0])
        z, zdot, _ = dynamics.interval(x[0], x[1], u, cfg.model.friction_mean, plant)
        x = np.array([z, zdot])
        states.append(x)
        controls.append(u)
        if in_goal_set(cfg, x):
            break
    time_to_goal = closed_loop_metrics(cfg, np.array(states))["time_to_goal_s"]
    return {"states": np.array(states).tolist(), "controls": controls,
            "time_to_goal_s": None if time_to_goal is None else round(time_to_goal, 9)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--configs", nargs="+", default=["hard", "paper-open"])
    ap.add_argument("--lattice", nargs=3, type=int, default=[400, 400, 41],
                    metavar=("NZ", "NZDOT", "LEVELS"), help="DP lattice (the reference's: 800 800 81)")
    ap.add_argument("--max-steps", type=int, default=40)
    ap.add_argument("--out", type=Path, default=Path("runs/dp-receding"))
    args = ap.parse_args(argv)
    nz, nzdot, levels = args.lattice
    if min(nz, nzdot) < 2 or levels < 2 or args.max_steps < 1:
        ap.error(f"--lattice {nz} {nzdot} {levels} needs cells >= 2 and levels >= 2, "
                 f"--max-steps {args.max_steps} >= 1")
    try:  # bad names fail before any work
        configs = [load_config(name) for name in args.configs]
    except ConfigError as exc:
        ap.error(str(exc))
    args.out.mkdir(parents=True, exist_ok=True)
    for cfg in configs:
        path = args.out / f"dp_receding_{cfg.name}.json"
        if path.exists() and json.loads(path.read_text())["lattice"] == args.lattice:
            print(f"{cfg.name}: kept {path}")
            continue
        run = receding_horizon(cfg, (nz, nzdot), levels, args.max_steps)
        fastest = round(dp.minimum_time(cfg, cells=(nz, nzdot), levels=levels).value, 9)
        result = {"config": cfg.name, "lattice": args.lattice, "dp_min_time_s": fastest,
                  "ratio_to_dp_min_time": (run["time_to_goal_s"] / fastest
                                           if run["time_to_goal_s"] is not None else None),
                  **run}
        write_json_atomic(path, result)
        print(f"{cfg.name}: receding-horizon optimum enters the goal after {run['time_to_goal_s']} s, "
              f"DP minimum time {fastest} s ({path})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
