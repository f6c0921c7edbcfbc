"""Command-line overrides of a problem's configuration, shared by ``fly``, ``run`` and ``compare``:
``--set PATH=VALUE`` for any field (``PATH`` as in a sweep spec's ``[grid]``, e.g.
``planner.iterations_later=2000``; ``VALUE`` a TOML value, or a bare word as a string), and the
weather of F-16 terrain following (the ``disturbance`` and ``wind_estimate`` sections)::

    --turbulence none|light|moderate|severe    (MIL-F-8785C severity / 20 ft wind 3 / 25, 4 / 50,
                                                6 / 75 ft/s; or --turbulence-severity with
                                                --turbulence-wind-fps)
    --wind-kts SPEED --wind-from-deg DIR        (a steady wind, DIR from true north)
    --estimate-wind                             (the filter estimates the wind; the planner uses it)

Every override is validated by the configuration classes before any work; a bad one is one line
naming the option, the value and the allowed range.
"""

from __future__ import annotations

import argparse
import tomllib
from typing import Any

from ppc_flight.commands.options import integer, number
from ppc_flight.errors import ConfigError, PPCInputError

#: the named turbulence levels of ``--turbulence`` (the ``disturbance.turbulence`` choices but
#: 'custom', which the explicit options select)
TURBULENCE_NAMES = ("none", "light", "moderate", "severe")


def add_override_arguments(parser: argparse.ArgumentParser, *, generic: bool = True) -> None:
    """The weather options and, with ``generic``, ``--set``."""
    if generic:
        parser.add_argument("--set", dest="overrides", action="append", default=[],
                            metavar="PATH=VALUE", type=_assignment,
                            help="set a configuration field, e.g. planner.iterations_later=2000 "
                                 "(repeatable; applied after the weather options)")
    parser.add_argument("--turbulence", choices=TURBULENCE_NAMES, default=None,
                        help="JSBSim's MIL-F-8785C turbulence in the plant: light (severity 3, "
                             "25 ft/s at 20 ft), moderate (4, 50), severe (6, 75) (default: the "
                             "configuration's, none)")
    parser.add_argument("--turbulence-severity", type=integer("--turbulence-severity", 0, 7),
                        default=None, help="explicit MIL-F-8785C severity (0-7) instead of a level")
    parser.add_argument("--turbulence-wind-fps", type=number("--turbulence-wind-fps", 0.0, 300.0),
                        default=None, help="explicit wind at 20 ft of the turbulence model, ft/s")
    parser.add_argument("--wind-kts", type=number("--wind-kts", 0.0, 200.0), default=None,
                        help="steady wind speed in the plant, kt (default: the configuration's, 0)")
    parser.add_argument("--wind-from-deg", type=number("--wind-from-deg", 0.0, 360.0), default=None,
                        help="direction the steady wind blows from, deg from true north")
    parser.add_argument("--estimate-wind", action="store_true",
                        help="estimate the steady wind online in the filter and plan with it")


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


def override_paths(args: argparse.Namespace) -> list[tuple[str, str, Any]]:
    """``(option, path, value)`` of every override the options ask for, in order."""
    out: list[tuple[str, str, Any]] = []
    explicit = args.turbulence_severity is not None or args.turbulence_wind_fps is not None
    if explicit and args.turbulence is not None:
        raise PPCInputError(f"--turbulence = {args.turbulence!r} and --turbulence-severity / "
                            "--turbulence-wind-fps: give a level or the explicit values, not both")
    if args.turbulence is not None:
        out.append(("--turbulence", "disturbance.turbulence", args.turbulence))
    if explicit:
        out.append(("--turbulence-severity", "disturbance.turbulence", "custom"))
        if args.turbulence_severity is not None:
            out.append(("--turbulence-severity", "disturbance.turbulence_severity",
                        args.turbulence_severity))
        if args.turbulence_wind_fps is not None:
            out.append(("--turbulence-wind-fps", "disturbance.turbulence_wind_20ft_fps",
                        args.turbulence_wind_fps))
    if args.wind_kts is not None:
        out.append(("--wind-kts", "disturbance.wind_kts", args.wind_kts))
    if args.wind_from_deg is not None:
        out.append(("--wind-from-deg", "disturbance.wind_from_deg", args.wind_from_deg))
    if args.estimate_wind:
        out.append(("--estimate-wind", "wind_estimate.estimate", True))
    out.extend(("--set", path, value) for path, value in getattr(args, "overrides", []))
    return out


def apply_overrides(config: Any, args: argparse.Namespace) -> Any:
    """``config`` (a frozen dataclass) with the overrides of ``args`` set, validated."""
    from ppc_flight.sweep.spec import set_path
    from ppc_flight.util.validation import from_mapping, to_dict

    overrides = override_paths(args)
    if not overrides:
        return config
    tree = to_dict(config)
    for option, path, value in overrides:
        try:
            set_path(tree, path, value)
        except ConfigError as e:
            hint = (" (the weather options apply to F-16 terrain following)"
                    if option != "--set" else "")
            raise PPCInputError(f"{option}: {e}{hint}") from None
    try:
        return from_mapping(type(config), tree)
    except ConfigError as e:
        options = ", ".join(sorted({option for option, _, _ in overrides}))
        raise PPCInputError(f"{options}: {e}") from None

