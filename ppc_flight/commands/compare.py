"""``ppc-flight compare``: PPC against the baselines (MPPI, CEM, gradient NMPC) on the same problem,
the same seeds and the same filter, at measured compute budgets per control step.

Writes ``compare.json``, ``compare.md``, ``compare.png`` (and ``runs.jsonl``, ``calibration.json``,
``compare_config.json``) into ``--out``; a re-run with the same ``--out`` resumes
(:mod:`ppc_flight.baselines.comparison`).
"""

from __future__ import annotations

import argparse
import json
import os

from ppc_flight.commands.carhill import DEFAULT_CONFIG as CARHILL_DEFAULT_CONFIG
from ppc_flight.commands.options import add_quiet, integer, number, workers

HELP = "PPC vs MPPI / CEM / NMPC on car-hill or the F-16: quality against measured compute per step"
INTERRUPTED = ("finished episodes are kept in --out (runs.jsonl, calibration.json) and a re-run "
               "with the same --out resumes")
CONTROLLER_NAMES = ("ppc", "mppi", "cem", "nmpc")
MAX_BUDGET_MS = 600_000.0


def controller_list(text: str) -> tuple[str, ...]:
    """``type=`` of ``--controllers``: a comma-separated list of known names, no repeats."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in CONTROLLER_NAMES]
    if not names or bad or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f"--controllers = {text!r}: allowed a comma-separated list of distinct names from "
            f"{','.join(CONTROLLER_NAMES)}")
    return names


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--problem", choices=("carhill", "f16"), default="carhill",
                   help="'carhill' (default) or 'f16' (terrain following on a short Jacksboro flight)")
    p.add_argument("--config", default=None,
                   help="car-hill: 'paper-open' (default), 'paper', 'hard' or a TOML file; f16: a "
                        "TOML file (default: the shipped f16_paper.toml)")
    p.add_argument("--controllers", type=controller_list, default=("ppc", "mppi", "cem"),
                   help="comma-separated, from ppc,mppi,cem,nmpc (default ppc,mppi,cem)")
    p.add_argument("--budget-ms", nargs="+", type=number("--budget-ms", 0.0, MAX_BUDGET_MS,
                                                          lo_open=True),
                   default=None, help="compute budgets per control step, ms (default: car-hill "
                                      "5 20; f16 1000)")
    p.add_argument("--seeds", type=integer("--seeds", 1, 100_000), default=None,
                   help="seeds 0..S-1, the same for every controller (default: car-hill 10, f16 1)")
    p.add_argument("--steps", type=integer("--steps", 1, 100_000), default=None,
                   help="car-hill: control steps per episode (default: the config's)")
    p.add_argument("--duration-s", type=number("--duration-s", 0.0, 3600.0, lo_open=True),
                   default=10.0, help="f16: flight time, s (default 10)")
    p.add_argument("--workers", type=workers("--workers"), default=1,
                   help="processes running episodes in parallel (default 1; calibrations run alone)")
    p.add_argument("--out", default=None, help="output folder (default runs/compare-<problem>-<config>)")
    add_quiet(p)


def _carhill(args):
    from ppc_flight.carhill.compare import CarHillComparison
    from ppc_flight.carhill.config import load_config, with_overrides
    from ppc_flight.util.validation import to_dict

    cfg = with_overrides(load_config(args.config or CARHILL_DEFAULT_CONFIG), steps=args.steps)
    return CarHillComparison(cfg), cfg.name, to_dict(cfg)


def _f16(args):
    from ppc_flight.terrain_following.compare import comparison_for

    adapter = comparison_for(args.config, args.duration_s)
    return adapter, adapter.name, adapter.fingerprint()


def run(args: argparse.Namespace) -> int:
    from ppc_flight.baselines.comparison import ComparisonSpec, run_comparison
    from ppc_flight.baselines.registry import FIRST_FACTOR, Setting, check_available
    from ppc_flight.errors import PPCInputError
    from ppc_flight.util.io import output_folder
    from ppc_flight.util.validation import to_dict

    if args.problem == "f16" and args.steps is not None:
        raise PPCInputError("--steps is for --problem carhill; the F-16 flies --duration-s")
    check_available(list(args.controllers), args.problem)
    adapter, config_name, config = _carhill(args) if args.problem == "carhill" else _f16(args)
    budgets = tuple(args.budget_ms or ((5.0, 20.0) if args.problem == "carhill" else (1000.0,)))
    if len(set(budgets)) != len(budgets):
        raise PPCInputError(f"--budget-ms {' '.join(f'{b:g}' for b in budgets)}: repeated budget")
    seeds = args.seeds or (10 if args.problem == "carhill" else 1)
    defaults = Setting.__dataclass_fields__
    fingerprint = {"problem": args.problem, "config": config, "first_factor": FIRST_FACTOR,
                   "mppi": to_dict(defaults["mppi"].default), "cem": to_dict(defaults["cem"].default)}
    spec = ComparisonSpec(tuple(args.controllers), budgets, tuple(range(seeds)), fingerprint)
    out = output_folder(args.out or os.path.join("runs", f"compare-{args.problem}-{config_name}"),
                        "--out")
    summary = run_comparison(adapter, spec, out, workers=args.workers, progress=not args.quiet)
    with open(out / "compare.md") as fh:
        print(fh.read(), end="")
    print(f"results in {out}/ (compare.json, compare.md, compare.png, runs.jsonl)")
    return 0 if summary else 1
