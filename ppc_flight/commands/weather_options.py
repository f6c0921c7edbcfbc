"""The weather of F-16 terrain following on the command line (the ``disturbance`` and
``wind_estimate`` sections of its configuration), options of ``fly`` and of the F-16's ``run``,
``compare`` and ``tune`` (:data:`WEATHER`, the F-16 entry's
:class:`~ppc_flight.harness.problem.ProblemOptions`)::

    --turbulence none|light|moderate|severe    (MIL-F-8785C severity / 20 ft wind 3 / 25, 4 / 50,
                                                6 / 75 ft/s; or --turbulence-severity with
                                                --turbulence-wind-fps)
    --wind-kts SPEED --wind-from-deg DIR        (a steady wind, DIR from true north)
    --estimate-wind                             (the filter estimates the wind; the planner uses it)
"""

from __future__ import annotations

import argparse
from typing import Any

from ppc_flight.commands.options import integer, number
from ppc_flight.errors import PPCInputError
from ppc_flight.harness.problem import ProblemOptions

#: the named turbulence levels of ``--turbulence`` (the ``disturbance.turbulence`` choices but
#: 'custom', which the explicit options select)
TURBULENCE_NAMES = ("none", "light", "moderate", "severe")


def add_weather_arguments(parser) -> None:
    """The weather options on ``parser`` (a parser or an argument group)."""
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


def weather_overrides(args: argparse.Namespace) -> list[tuple[str, str, Any]]:
    """``(option, config path, value)`` of every weather option given, in order."""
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
    return out


#: the weather as the F-16 entry's own options
WEATHER = ProblemOptions("F-16 weather (the plant's disturbance, the filter's wind estimate)",
                         add_weather_arguments, weather_overrides)
