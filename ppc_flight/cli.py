"""The ``ppc-flight`` command.

Each sub-command lives in its own module that provides ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args) -> int``.  :class:`~ppc_flight.errors.PPCInputError` raised anywhere below becomes
a one-line message on stderr and exit code 2 (argparse's own usage errors also exit with 2).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ppc_flight.errors import PPCInputError

#: sub-command name -> module implementing it
COMMANDS = {
    "fly": "ppc_flight.commands.fly",
    "carhill": "ppc_flight.commands.carhill",
    "bench": "ppc_flight.commands.bench",
    "terrain-ref": "ppc_flight.commands.terrain_ref",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ppc-flight",
        description="Particle Predictive Control: particle filter + SAME planner experiments.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except PPCInputError as e:
        print(f"ppc-flight {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ppc-flight {args.command}: interrupted; finished results are kept and a re-run "
              "with the same --out resumes", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
