"""``ppc-flight compare``: PPC against the baselines (MPPI, CEM, gradient NMPC) on any registered
problem, the same seeds and the same filter, at measured compute budgets per control step.

Writes ``compare.json``, ``compare.md``, ``compare.png`` (and ``runs.jsonl``, ``calibration.json``,
``compare_config.json``) into ``--out``; a re-run with the same ``--out`` resumes
(:mod:`ppc_flight.harness.comparison`).
"""

from __future__ import annotations

import argparse
import os

from ppc_flight.commands.options import add_quiet, number
from ppc_flight.commands.problem_options import add_problem_arguments, experiment_of

HELP = ("PPC vs MPPI / CEM / NMPC on a registered problem: quality against measured compute per "
        "step")
INTERRUPTED = ("finished episodes are kept in --out (runs.jsonl, calibration.json) and a re-run "
               "with the same --out resumes")
MAX_BUDGET_MS = 600_000.0


def controller_list(text: str) -> tuple[str, ...]:
    """``type=`` of ``--controllers``: a comma-separated list of registered names, no repeats."""
    from ppc_flight.harness.registry import controller_names

    known = controller_names()
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in known]
    if not names or bad or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f"--controllers = {text!r}: allowed a comma-separated list of distinct names from "
            f"{','.join(known)}")
    return names


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_problem_arguments(p, default_problem="carhill")
    p.add_argument("--controllers", type=controller_list, default=("ppc", "mppi", "cem"),
                   help="comma-separated registered controllers (default ppc,mppi,cem)")
    p.add_argument("--budget-ms", nargs="+", type=number("--budget-ms", 0.0, MAX_BUDGET_MS,
                                                          lo_open=True),
                   default=None, help="compute budgets per control step, ms (default: the "
                                      "problem's, e.g. car-hill 5 20, f16 1000)")
    p.add_argument("--out", default=None, help="output folder (default runs/compare-<problem>-<config>)")
    add_quiet(p)


def run(args: argparse.Namespace) -> int:
    from ppc_flight.errors import PPCInputError
    from ppc_flight.harness.comparison import ComparisonSpec, run_comparison
    from ppc_flight.harness.registry import check_controllers, problem
    from ppc_flight.util.io import output_folder

    entry = problem(args.problem)
    check_controllers(args.controllers, entry)
    defaults = entry.compare
    entry, label, experiment = experiment_of(args, defaults.steps)
    budgets = tuple(args.budget_ms or defaults.budgets_ms)
    if len(set(budgets)) != len(budgets):
        raise PPCInputError(f"--budget-ms {' '.join(f'{b:g}' for b in budgets)}: repeated budget")
    seeds = args.seeds or defaults.seeds
    spec = ComparisonSpec(tuple(args.controllers), budgets, tuple(range(seeds)))
    out = output_folder(args.out or os.path.join("runs", f"compare-{entry.name}-{label}"), "--out")
    summary = run_comparison(experiment, spec, out, workers=args.workers, progress=not args.quiet)
    with open(out / "compare.md") as fh:
        print(fh.read(), end="")
    print(f"results in {out}/ (compare.json, compare.md, compare.png, runs.jsonl)")
    return 0 if summary else 1
