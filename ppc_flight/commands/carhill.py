"""``ppc-flight carhill``: the car-up-the-hill experiment (paper Section 5.1)."""

from __future__ import annotations

import argparse
import json
import os

from ppc_flight.carhill.config import load_config, with_overrides
from ppc_flight.carhill.experiment import run_experiment
from ppc_flight.errors import PPCInputError

HELP = "car up the hill: PPC closed loop over seeds, DP reference, Figures 2-3"


def _positive(name):
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} must be an integer") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{name} = {value} is out of range: allowed [1, inf)")
        return value
    return parse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", default="paper",
                   help="'paper' (default), 'hard' or a path to a TOML file (see experiments/configs)")
    p.add_argument("--seeds", type=_positive("--seeds"), default=10,
                   help="number of seeds, run as seeds 0..S-1 (default 10)")
    p.add_argument("--steps", type=_positive("--steps"), default=None,
                   help="control steps per episode (default: the config's, 40 = 4 s)")
    p.add_argument("--workers", type=_positive("--workers"), default=None,
                   help="processes running seeds in parallel (default: the number of cores)")
    p.add_argument("--sampler", choices=("paper", "tempered"), default=None,
                   help="'paper': Algorithms 1-3 exactly as written in every horizon; 'tempered': "
                        "parallel tempering in the first horizon (default: the config's)")
    p.add_argument("--iterations-first", type=_positive("--iterations-first"), default=None,
                   help="override the first horizon's MCMC iterations")
    p.add_argument("--iterations-later", type=_positive("--iterations-later"), default=None,
                   help="override the later horizons' MCMC iterations")
    p.add_argument("--out", default=None, help="output folder (default runs/carhill-<config>)")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    cfg = with_overrides(load_config(args.config), steps=args.steps, sampler=args.sampler,
                         iterations_first=args.iterations_first,
                         iterations_later=args.iterations_later)
    out = args.out or os.path.join("runs", f"carhill-{cfg.name}")
    if os.path.exists(out) and not os.path.isdir(out):
        raise PPCInputError(f"--out {out!r} exists and is not a folder")
    workers = args.workers or min(os.cpu_count() or 1, args.seeds)
    summary = run_experiment(cfg, list(range(args.seeds)), workers, out, progress=not args.quiet)
    print(json.dumps(summary, indent=2))
    print(f"results in {out}/ (summary.json, runs.jsonl, fig2_log_reward.png, fig3_trajectory.png)")
    return 0
