"""Reproduce the paper's F-16 terrain-following run (Section 5.2, Figures 5 and 6): the whole
default Jacksboro route (about 206 s of flight at 600 km/h) with the shipped configuration.

    python experiments/f16_terrain_following.py --out DIR [--plant f16|f16sl] [fly options ...]

Any further option is passed to ``ppc-flight fly`` (e.g. ``--dem PATH --start LAT LON --end LAT
LON``); ``--duration-s`` defaults to the whole route here.  Writes what ``fly`` writes:
``steps.jsonl`` (as it flies; a re-run with the same ``--out`` resumes), ``summary.json``,
``flight_log.npz``, ``fig5_profile.png``, ``fig6_map.png`` and ``fig_mismatch.png`` (the
filter's online estimates of the model mismatch).  With 4000 iterations per horizon this takes
about 3-4x the flown time on 2 cores (~12 min).
"""

from __future__ import annotations

import sys

from ppc_flight.cli import main as ppc_flight


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--duration-s" not in argv:
        argv += ["--duration-s", "7200"]      # the flight ends with the reference
    return ppc_flight(["fly", *argv])


if __name__ == "__main__":
    sys.exit(main())
