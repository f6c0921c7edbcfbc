"""``ppc-flight bench``: performance of the PPC core on car up the hill, written as JSON
(measurements in :mod:`ppc_flight.carhill.benchmark`)."""

from __future__ import annotations

import argparse
import json
import sys

from ppc_flight.commands.options import add_quiet, workers

HELP = "benchmark the PPC core on car up the hill (JSON)"
INTERRUPTED = "nothing was written (bench writes its JSON file at the end)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", default="paper", help="car configuration (default paper)")
    p.add_argument("--out", default="bench_carhill.json", help="JSON file to write")
    p.add_argument("--pool-workers", type=workers("--pool-workers"), default=2,
                   help="pool evaluator size (default 2)")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (smoke test)")
    add_quiet(p)


def run(args: argparse.Namespace) -> int:
    from ppc_flight.carhill.benchmark import run_benchmark
    from ppc_flight.carhill.config import load_config
    from ppc_flight.util.io import output_file, write_json_atomic

    cfg = load_config(args.config)
    out = output_file(args.out, "--out")
    if not args.quiet:
        print(f"bench: measuring car up the hill ({cfg.name}) ...", file=sys.stderr, flush=True)
    result = run_benchmark(cfg, args.pool_workers, args.quick)
    write_json_atomic(out, result)
    print(json.dumps(result, indent=2))
    print(f"written to {out}")
    return 0
