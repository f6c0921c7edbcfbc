"""The options that choose a registered problem and its episodes, shared by ``ppc-flight run``,
``compare`` and ``tune``: ``--problem``, ``--config``, ``--seeds``, ``--steps``, ``--workers``,
``--set`` (:mod:`ppc_flight.commands.config_overrides`), the problem's own options (its
:class:`~ppc_flight.harness.problem.ProblemOptions`, e.g. the F-16's weather: there once
``--problem`` names it, in ``--help`` as well) and the
:class:`~ppc_flight.harness.experiment.Experiment` they make (validated before any work)."""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

from ppc_flight.commands.config_overrides import add_set_argument, apply_overrides
from ppc_flight.commands.options import integer, workers

MAX_SEEDS = 100_000


def add_problem_arguments(p: argparse.ArgumentParser, *, default_problem: str | None) -> None:
    """``--problem`` (from the registry), ``--config``, ``--seeds``, ``--steps``, ``--workers``,
    ``--set`` and, deferred until the arguments are seen (``p`` a
    :class:`~ppc_flight.cli.OneLineParser`), the options of the problem they name."""
    from ppc_flight.harness.registry import problem_names

    names = problem_names()
    p.add_argument("--problem", choices=names, default=default_problem,
                   required=default_problem is None,
                   help=f"a registered problem: {', '.join(names)}"
                        + (f" (default {default_problem})" if default_problem else ""))
    p.add_argument("--config", default=None,
                   help="a shipped configuration of the problem or a TOML file (default: the "
                        "problem's default)")
    p.add_argument("--seeds", type=integer("--seeds", 1, MAX_SEEDS), default=None,
                   help="seeds 0..S-1, the same plant disturbances for every controller")
    p.add_argument("--steps", type=integer("--steps", 1, 100_000), default=None,
                   help="control steps per episode (default: the configuration's)")
    p.add_argument("--workers", type=workers("--workers"), default=1,
                   help="processes running episodes in parallel (default 1: in this process)")
    add_set_argument(p)
    p.epilog = f"a problem's own options: {p.prog} --problem NAME --help"
    p.set_defaults(unknown_hint=p.epilog)
    p.defer(functools.partial(_add_options_of_problem, default_problem=default_problem))


def named_problem(args: list[str], default: str | None) -> str | None:
    """The value of the last ``--problem NAME`` or ``--problem=NAME`` in the argument strings
    ``args`` (``default`` if none)."""
    name = default
    for i, arg in enumerate(args):
        if arg == "--problem" and i + 1 < len(args):
            name = args[i + 1]
        elif arg.startswith("--problem="):
            name = arg.partition("=")[2]
    return name


def _add_options_of_problem(p: argparse.ArgumentParser, args: list[str], *,
                            default_problem: str | None) -> None:
    """The options of the problem ``args`` name, as a group of ``p``; none for an unknown or
    unloadable problem (parsing, or the command, says why)."""
    from ppc_flight.errors import PPCInputError
    from ppc_flight.harness.registry import problem, problem_names

    name = named_problem(args, default_problem)
    if name not in problem_names():
        return
    try:
        options = problem(name).options
    except PPCInputError:
        return
    if options is not None:
        options.add(p.add_argument_group(options.title))


def experiment_of(args: argparse.Namespace, steps: int | None = None):
    """The problem entry, the loaded config's label and the
    :class:`~ppc_flight.harness.experiment.Experiment` of the parsed options (``steps``: the
    default when ``--steps`` is not given)."""
    from ppc_flight.harness import registry
    from ppc_flight.harness.experiment import Experiment

    from ppc_flight.errors import PPCInputError

    entry = registry.problem(args.problem)
    try:
        config = entry.load_config(args.config)
    except PPCInputError as e:
        raise PPCInputError(f"--config = {args.config!r} (problem {entry.name}: "
                            f"{entry.config_choices()}): {e}") from None
    config = apply_overrides(config, args, entry.options)
    label = Path(args.config).stem if args.config else (entry.default_config or "default")
    return entry, label, Experiment(entry.name, config, steps=args.steps or steps)
