"""Command-line overrides of a problem's configuration, shared by ``fly``, ``run``, ``compare`` and
``tune``: ``--set PATH=VALUE`` for any field (``PATH`` as in a sweep spec's ``[grid]``, e.g.
``planner.iterations_later=2000``; ``VALUE`` a TOML value, or a bare word as a string), after the
problem's own options (:class:`~ppc_flight.harness.problem.ProblemOptions`, e.g. the F-16's
weather: :mod:`ppc_flight.commands.weather_options`).

Every override is validated by the configuration classes before any work; a bad one is one line
naming the option, the value and the allowed range.
"""

from __future__ import annotations

import argparse
import tomllib
from typing import Any

from ppc_flight.errors import ConfigError, PPCInputError


def add_set_argument(parser: argparse.ArgumentParser) -> None:
    """``--set PATH=VALUE`` (repeatable)."""
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="PATH=VALUE", type=_assignment,
                        help="set a configuration field, e.g. planner.iterations_later=2000 "
                             "(repeatable; applied after the problem's own options)")


def _assignment(text: str) -> tuple[str, Any]:
    """``type=`` of ``--set``: ``PATH=VALUE`` with the value parsed as TOML (else a string)."""
    path, sep, value = text.partition("=")
    if not sep or not path.strip():
        raise argparse.ArgumentTypeError(f"--set = {text!r} must be PATH=VALUE, e.g. "
                                         "planner.iterations_later=2000")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    return path.strip(), parsed


def apply_overrides(config: Any, args: argparse.Namespace, options=None) -> Any:
    """``config`` (a frozen dataclass) with the overrides of ``args`` set, validated: those of
    the problem's ``options`` (a :class:`~ppc_flight.harness.problem.ProblemOptions`, or None),
    then ``--set``."""
    from ppc_flight.sweep.spec import set_path
    from ppc_flight.util.validation import from_mapping, to_dict

    overrides = [] if options is None else list(options.overrides(args))
    overrides += [("--set", path, value) for path, value in getattr(args, "overrides", [])]
    if not overrides:
        return config
    tree = to_dict(config)
    for option, path, value in overrides:
        try:
            set_path(tree, path, value)
        except ConfigError as e:
            raise PPCInputError(f"{option}: {e}") from None
    try:
        return from_mapping(type(config), tree)
    except ConfigError as e:
        options = ", ".join(sorted({option for option, _, _ in overrides}))
        raise PPCInputError(f"{options}: {e}") from None
