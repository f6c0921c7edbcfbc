"""Benchmark of ``ppc-flight terrain-ref`` (its targets).

Measures, in one run:

* the whole command (a fresh Python process: imports, numba cache load, DEM read and reprojection,
  DP, profile, CSV/GeoJSON/summary/PNG) on the Jacksboro default route (~30 km, +-2 km, 90 m grid)
  and on the Big Tujunga 30 m DEM (``../shared/dems/``) on a 30 km west-east route, +-2 km: the
  median and max of ``--repeats`` runs after one warm-up run (which fills numba's cache);
* in-process stage times (DEM load, DP segment costs, DP recursion, vertical profile) for the same
  two cases, best of ``--repeats``;
* the reference's mean altitude against the straight line's (same vertical limits).

Targets: Jacksboro whole command <= 3 s; Big Tujunga <= 15 s; mean altitude clearly below the
straight line's.  Writes JSON to stdout and to ``--out DIR/bench_terrain.json``.

    .venv/bin/python experiments/bench_terrain.py [--out DIR] [--repeats 3]
"""

from __future__ import annotations

import argparse
import importlib
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEMS = ROOT.parent / "shared" / "dems"
TUJUNGA = DEMS / "topotoolbox_srtm_bigtujunga30m_utm11.tif"
TUJUNGA_ROUTE = ((34.32, -118.3125), (34.32, -117.9864))      # 30.0 km west -> east
TARGETS_S = {"jacksboro": 3.0, "bigtujunga": 15.0}


def _command_prefix() -> tuple[list[str], str]:
    """The real ``ppc-flight`` when every registered command imports and terrain-ref is one of
    them; otherwise ``ppc_flight.cli.main`` with only terrain-ref registered (said in the JSON)."""
    import ppc_flight.cli as cli

    try:
        registered = "terrain-ref" in cli.COMMANDS
        for module in cli.COMMANDS.values():
            importlib.import_module(module)
    except ImportError:
        registered = False
    if registered:
        return [sys.executable, "-m", "ppc_flight.cli", "terrain-ref"], "ppc-flight terrain-ref"
    code = ("import sys, ppc_flight.cli as c; c.COMMANDS = {'terrain-ref': 'ppc_flight.commands.terrain_ref'};"
            " sys.exit(c.main(sys.argv[1:]))")
    return [sys.executable, "-c", code, "terrain-ref"], "ppc_flight.cli.main with only terrain-ref"


def _whole_command(args: list[str], repeats: int) -> dict:
    prefix, how = _command_prefix()
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats + 1):
            t0 = time.perf_counter()
            subprocess.run([*prefix, *args, "--out", tmp], check=True, capture_output=True)
            if i:                                   # run 0 is the warm-up
                times.append(time.perf_counter() - t0)
        summary = json.loads((Path(tmp) / "summary.json").read_text())
    keys = ("length_m", "straight_line_length_m", "mean_alt_m", "straight_line_mean_alt_m",
            "min_agl_m", "max_turn_rate_deg_s", "max_lateral_dev_m", "max_climb_deg", "compute_s")
    return {"command": how, "args": args, "median_s": statistics.median(times), "max_s": max(times),
            "runs_s": times, **{k: summary[k] for k in keys}}


def _stages(dem: str, start, end, repeats: int) -> dict:
    from ppc_flight.terrain.lateral import corridor_dp, make_grid, segment_costs
    from ppc_flight.terrain.reference import ReferenceConfig, _profile
    from ppc_flight.terrain.route import terrain_for_route

    config = ReferenceConfig()
    best = {}

    def timed(name, fn):
        t0 = time.perf_counter()
        out = fn()
        best[name] = min(best.get(name, np.inf), time.perf_counter() - t0)
        return out

    for _ in range(repeats + 1):
        terrain = timed("load_s", lambda: terrain_for_route(dem, None, start, end, config.corridor_m))
        a = terrain.lonlat_to_local(start[1], start[0])
        b = terrain.lonlat_to_local(end[1], end[0])
        grid = make_grid((float(a[0]), float(a[1])), (float(b[0]), float(b[1])), config.corridor_m,
                         terrain.dx_m, 0.0, config.turn_radius_m, config.max_heading_offset_deg)
        u, v = grid.axes
        cost = timed("segment_costs_s", lambda: segment_costs(
            *terrain.grid_args(), grid.a_m[0], grid.a_m[1], u[0], u[1], v[0], v[1], grid.stage_m,
            grid.lateral_step_m, grid.n_stages, grid.n_half, grid.max_slope))
        allowed = grid.allowed_turns(config.turn_radius_m)
        j, _ = timed("dp_s", lambda: corridor_dp(cost * grid.stage_m, allowed, grid.n_half,
                                                 grid.max_slope))
        vertices = np.stack(grid.points(np.arange(grid.n_stages + 1), j), axis=1)
        timed("profile_s", lambda: _profile(terrain, vertices, config))
    return {"grid_cells": list(terrain.shape), "cell_m": terrain.dx_m, "stages": grid.n_stages,
            "lateral_nodes": 2 * grid.n_half + 1, "slopes": 2 * grid.max_slope + 1, **best}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/bench", help="output folder")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    from ppc_flight.terrain.jacksboro import DEFAULT_ROUTE

    result = {"machine": platform.platform(), "python": platform.python_version(),
              "targets_s": TARGETS_S, "cases": {}}
    cases = {"jacksboro": ("jacksboro", DEFAULT_ROUTE)}
    if TUJUNGA.is_file():
        cases["bigtujunga"] = (str(TUJUNGA), TUJUNGA_ROUTE)
    else:
        result["skipped"] = f"bigtujunga: {TUJUNGA} is absent"
    for name, (dem, (start, end)) in cases.items():
        cli_args = ["--dem", dem] + ([] if dem == "jacksboro" else
                                     ["--start", *map(str, start), "--end", *map(str, end)])
        case = {"whole": _whole_command(cli_args, args.repeats),
                "stages": _stages(dem, start, end, args.repeats)}
        case["met"] = case["whole"]["median_s"] <= TARGETS_S[name]
        case["mean_alt_below_straight_m"] = (case["whole"]["straight_line_mean_alt_m"]
                                             - case["whole"]["mean_alt_m"])
        result["cases"][name] = case
    text = json.dumps(result, indent=2)
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_terrain.json").write_text(text)


if __name__ == "__main__":
    main()
