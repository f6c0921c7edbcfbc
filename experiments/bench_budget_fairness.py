"""Benchmark of how well ``compare`` holds its budgets on a busy machine: the same comparison in
each budget mode while CPU-bound processes run beside it, started and stopped by this script.
Writes ``DIR/bench_budget_fairness.json`` and ``DIR/bench_budget_fairness.md``; every number comes
from this one run.

    python experiments/bench_budget_fairness.py --out DIR [--modes deadline calibrated]
        [--busy 2] [--problem pendulum] [--controllers ppc,mppi,cem,nmpc] [--budget-ms 10 30]
        [--seeds 5] [--steps K]

``experiments/results_pages.py budgets`` runs it and writes its results page.

For each mode: ``ppc-flight compare --budget-mode MODE`` into ``DIR/<mode>/`` with ``--busy``
processes spinning (``while True: pass``) from before its calibration to its end, and per
controller and budget the median and p95 wall-clock compute per later step as ratios of the
budget, the median CPU time per later step, the median load average, and the budget check of
``compare.json`` (met: median within 10 % either way and p95 at most 1.5x; converged: a gradient
method that stopped early, converged).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
from pathlib import Path

from ppc_flight.cli import main as ppc_flight
from ppc_flight.harness.results_page import table
from ppc_flight.util.io import atomic_file, write_json_atomic

SPIN = "while True: pass"


def spinning(count: int) -> list[subprocess.Popen]:
    """``count`` CPU-bound processes (each one core's worth of load)."""
    return [subprocess.Popen([sys.executable, "-c", SPIN]) for _ in range(count)]


def stop(processes: list[subprocess.Popen]) -> None:
    for p in processes:
        p.terminate()
    for p in processes:
        p.wait(timeout=30)


def run_mode(mode: str, args, out: Path) -> list[dict]:
    """One comparison in ``mode`` under load; its rows with the measured ratios."""
    argv = ["compare", "--problem", args.problem, "--controllers", args.controllers,
            "--budget-ms", *[f"{b:g}" for b in args.budget_ms], "--seeds", str(args.seeds),
            "--budget-mode", mode, "--tuned", "none", "--out", str(out / mode), "--quiet"]
    if args.steps is not None:
        argv += ["--steps", str(args.steps)]
    busy = spinning(args.busy)
    try:
        code = ppc_flight(argv)
    finally:
        stop(busy)
    if code != 0:
        raise SystemExit(f"ppc-flight {' '.join(argv)} failed with exit code {code}")
    summary = json.loads((out / mode / "compare.json").read_text())
    return [{"mode": mode, "controller": r["controller"], "budget_ms": r["budget"],
             "median_ratio": r["median_ratio"], "p95_ratio": r["p95_ratio"],
             "median_cpu_ms": r["median_cpu_ms"], "median_load": r["median_load"],
             "check": r["budget_check"], "units": r["units"]} for r in summary["rows"]]


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True)
    p.add_argument("--modes", nargs="+", default=["deadline", "calibrated"],
                   choices=("deadline", "calibrated"))
    p.add_argument("--busy", type=int, default=2)
    p.add_argument("--problem", default="pendulum")
    p.add_argument("--controllers", default="ppc,mppi,cem,nmpc")
    p.add_argument("--budget-ms", nargs="+", type=float, default=[10.0, 30.0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--steps", type=int, default=None)
    return p


def measure(args: argparse.Namespace) -> dict:
    """Every mode's comparison under load (module docstring); writes and returns the JSON."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [row for mode in args.modes for row in run_mode(mode, args, out)]
    result = {"date": datetime.date.today().isoformat(), "cpus": os.cpu_count(),
              "busy_processes": args.busy, "problem": args.problem,
              "controllers": args.controllers, "budgets_ms": args.budget_ms,
              "seeds": args.seeds, "rows": rows}
    write_json_atomic(out / "bench_budget_fairness.json", result)
    return result


def markdown(result: dict) -> list[str]:
    """The table of :func:`measure`'s result."""
    return [f"Budgets held with {result['busy_processes']} CPU-bound processes beside the "
            f"comparison ({result['cpus']} cores; {result['problem']}, {result['seeds']} seeds):",
            "", *table(result["rows"], [
                ("mode", "mode", "s"), ("controller", "controller", "s"),
                ("budget_ms", "budget ms", "g"), ("units", "knob", "d"),
                ("median_ratio", "median / budget", ".2f"), ("p95_ratio", "p95 / budget", ".2f"),
                ("median_cpu_ms", "median CPU ms", ".3g"), ("median_load", "load", ".2f"),
                ("check", "check", "s")])]


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    lines = markdown(measure(args))
    with atomic_file(Path(args.out) / "bench_budget_fairness.md") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
