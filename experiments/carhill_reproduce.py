"""Reproduce the car-up-the-hill results (paper Section 5.1): the shipped configurations as
shipped, and with the paper's sampler (Algorithms 1-3 as written) from each first-horizon start
u0; >= 50 seeds; the DP grid-convergence table.

    python experiments/carhill_reproduce.py --seeds 50 --out runs/carhill-reproduce

writes ``OUT/<config>-<sampler>-u0_<u0>/`` (the ``ppc-flight carhill`` outputs, resumable),
``OUT/dp_convergence.json`` and ``OUT/table.md`` (the results table, one row per run
folder in OUT, so that a later invocation with other ``--samplers``/``--u0`` adds rows).
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import replace
from pathlib import Path

from ppc_flight.carhill import dp
from ppc_flight.carhill.config import load_config, with_overrides
from ppc_flight.carhill.experiment import run_experiment
from ppc_flight.util.io import write_json_atomic

COLUMNS = ("success_rate", "success_rate_ci95", "reached_goal_rate", "trapped_in_valley_rate",
           "first_horizon_optimal_rate",
           "det_first_horizon_optimal_rate", "dp_first_horizon_log_reward",
           "median_first_horizon_log_reward", "median_time_to_goal_s", "dp_min_time_s",
           "first_horizon_s", "median_step_ms", "episode_s", "acceptance_control",
           "acceptance_state", "median_plan_jitter", "fig2_fraction_neg_inf")


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.3g}"
    if isinstance(value, list):
        return "-".join(f"{v:.2f}" for v in value)
    return str(value)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--configs", nargs="+", default=["paper", "paper-open", "hard"])
    ap.add_argument("--samplers", nargs="+", default=["shipped", "paper"],
                    choices=("shipped", "paper", "tempered"),
                    help="'shipped': each configuration as shipped; 'paper': Algorithms 1-3 as "
                         "written in every horizon, from each --u0; 'tempered': parallel "
                         "tempering in the first horizon (ppc-flight carhill --sampler)")
    ap.add_argument("--u0", nargs="+", default=["zeros", "push", "restarts"],
                    help="first-horizon starts tried with the paper's sampler (the other "
                         "samplers run from the configuration's u0)")
    ap.add_argument("--out", default="runs/carhill-reproduce")
    args = ap.parse_args()
    out = Path(args.out)
    for name in args.configs:
        shipped = load_config(name)
        for sampler in args.samplers:
            for u0 in (args.u0 if sampler == "paper" else [shipped.planner.u0]):
                cfg = with_overrides(shipped, sampler=None if sampler == "shipped" else sampler)
                cfg = replace(cfg, planner=replace(cfg.planner, u0=u0))
                # named by the first horizon's sampler: a configuration that ships the paper's
                # sampler from u0 = zeros runs once for 'shipped' and 'paper'
                run_experiment(cfg, list(range(args.seeds)), args.workers,
                               out / f"{name}-{cfg.planner.same.sampler}-u0_{u0}")
    rows = []  # every run in OUT, also those of earlier invocations (e.g. fewer seeds of a sampler)
    for summary in sorted(out.glob("*/summary.json")):
        s = json.loads(summary.read_text())
        rows.append((s["config"], f"{s['sampler']}, u0 {s['u0']} ({len(s['seeds'])} seeds)", s))
    conv_file = out / "dp_convergence.json"
    conv = json.loads(conv_file.read_text()) if conv_file.exists() else {}
    missing = [n for n in args.configs if n not in conv]
    if missing:
        conv |= {n: dp.grid_convergence(load_config(n)) for n in missing}
        write_json_atomic(conv_file, conv)
    lines = ["| config | sampler | " + " | ".join(COLUMNS) + " |",
             "|---|---|" + "---|" * len(COLUMNS)]
    for name, sampler, s in rows:
        cells = [_cell(s[c]) for c in COLUMNS]
        lines.append(f"| {name} | {sampler} | " + " | ".join(cells) + " |")
    lines += ["", "DP grid convergence (cells z x zdot, control levels: horizon optimum, min time):"]
    for name, table in conv.items():
        lines.append(f"- {name}: " + "; ".join(
            f"{r['cells'][0]}x{r['cells'][1]}/{r['levels']}: {r['horizon_log_reward']:.3f}, "
            f"{r['min_time_s']:.1f} s" for r in table))
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
