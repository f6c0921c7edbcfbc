"""``ppc-flight terrain-ref``: a terrain-following reference trajectory over a DEM.

With no arguments it uses matplotlib's embedded Jacksboro DEM and its documented default route
(:data:`ppc_flight.terrain.jacksboro.DEFAULT_ROUTE`, 30 km north-west to south-east across the
ridges).  ``--dem synthetic`` writes a seeded synthetic ridge DEM into ``--out`` and flies across
it.  Writes ``reference.csv``, ``reference.geojson``, ``summary.json`` and ``reference.png``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from ppc_flight.util.validation import to_dict
from ppc_flight.errors import PPCInputError

HELP = "terrain-following reference trajectory over a DEM (CSV, GeoJSON, summary, figure)"

#: synthetic DEM: default route 3 km in from the west and east edges, across the middle
_SYNTHETIC_INSET_M = 3000.0


def add_route_arguments(parser: argparse.ArgumentParser) -> None:
    """The DEM and route options shared by ``terrain-ref`` and ``fly``."""
    parser.add_argument("--dem", default="jacksboro",
                        help="'jacksboro' (embedded, default), 'synthetic', or a raster file GDAL reads")
    parser.add_argument("--crs", default=None,
                        help="CRS of the DEM file when it has none (or to override it), e.g. EPSG:4326")
    parser.add_argument("--start", nargs=2, type=float, metavar=("LAT", "LON"),
                        help="start point (deg); default: the DEM's default route")
    parser.add_argument("--end", nargs=2, type=float, metavar=("LAT", "LON"),
                        help="end point (deg); default: the DEM's default route")
    parser.add_argument("--corridor-m", type=float, default=2000.0,
                        help="maximum lateral deviation from the straight line (m, default 2000)")
    parser.add_argument("--turn-rate-deg-s", type=float, default=10.0,
                        help="maximum turn rate (deg/s, default 10)")
    parser.add_argument("--clearance-m", type=float, default=50.0,
                        help="minimum height above ground (m, default 50)")
    parser.add_argument("--max-climb-deg", type=float, default=15.0,
                        help="maximum climb angle (deg, default 15)")
    parser.add_argument("--max-dive-deg", type=float, default=None,
                        help="maximum dive angle (deg, default: --max-climb-deg)")
    parser.add_argument("--resolution-m", type=float, default=None,
                        help="grid cell size after reprojection (m; default 90 for jacksboro, else native)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_route_arguments(parser)
    parser.add_argument("--seed", type=int, default=0, help="seed of --dem synthetic (default 0)")
    parser.add_argument("--speed-kmh", type=float, default=600.0, help="ground speed (km/h, default 600)")
    parser.add_argument("--lateral-step-m", type=float, default=0.0,
                        help="DP lateral node spacing (m; default: the grid cell size)")
    parser.add_argument("--stage-m", type=float, default=0.0,
                        help="DP stage spacing (m; default 2 sqrt(turn radius x lateral step))")
    parser.add_argument("--dt-s", type=float, default=0.0,
                        help="sample reference.csv every DT seconds (default: every track node, <= 10 m)")
    parser.add_argument("--out", default="out/terrain-ref", help="output folder (default out/terrain-ref)")


def route_reference(args: argparse.Namespace, out: Path, speed_kmh: float, **config_fields):
    """From the options of :func:`add_route_arguments`: ``(config, dem, start, end, terrain,
    reference, info)`` -- the validated ReferenceConfig (``config_fields`` add e.g. DP spacings),
    the DEM and route, the reprojected terrain and the reference trajectory."""
    from ppc_flight.terrain.reference import ReferenceConfig, make_reference
    from ppc_flight.terrain.route import terrain_for_route

    config = ReferenceConfig(
        corridor_m=args.corridor_m, speed_kmh=speed_kmh, turn_rate_deg_s=args.turn_rate_deg_s,
        clearance_m=args.clearance_m, max_climb_deg=args.max_climb_deg,
        max_dive_deg=args.max_climb_deg if args.max_dive_deg is None else args.max_dive_deg,
        **config_fields)
    if args.resolution_m is not None and not (1.0 <= args.resolution_m <= 5000.0):
        raise PPCInputError(f"--resolution-m = {args.resolution_m} is out of range: allowed [1, 5000]")
    out.mkdir(parents=True, exist_ok=True)
    dem, start, end = dem_and_route(args, out)
    terrain = terrain_for_route(dem, args.crs, start, end, config.corridor_m, args.resolution_m)
    reference, info = make_reference(terrain, start, end, config)
    return config, dem, start, end, terrain, reference, info


def run(args: argparse.Namespace) -> int:
    from ppc_flight.terrain.output import plot_reference, summarise, write_csv, write_geojson

    t0 = time.perf_counter()
    if args.dt_s < 0.0:
        raise PPCInputError(f"--dt-s = {args.dt_s} must be >= 0 (0 = every track node)")
    out = Path(args.out)
    config, dem, start, end, terrain, ref, info = route_reference(
        args, out, args.speed_kmh, lateral_step_m=args.lateral_step_m, stage_m=args.stage_m)
    info_compute_s = time.perf_counter() - t0
    table = ref.resample(args.dt_s) if args.dt_s > 0.0 else ref
    write_csv(out / "reference.csv", table)
    write_geojson(out / "reference.geojson", ref, info, terrain)
    summary = summarise(ref, info, config)
    summary.update(compute_s=info_compute_s, dem=str(dem), local_crs=str(terrain.crs),
                   start_latlon=list(start), end_latlon=list(end), config=to_dict(config))
    plot_reference(out / "reference.png", ref, info, terrain, config)
    summary["total_s"] = time.perf_counter() - t0
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"terrain-ref: {summary['length_m'] / 1000:.1f} km path (straight {info.grid.length_m / 1000:.1f} km), "
          f"mean altitude {summary['mean_alt_m']:.0f} m vs straight line {summary['straight_line_mean_alt_m']:.0f} m, "
          f"min AGL {summary['min_agl_m']:.2f} m, max turn {summary['max_turn_rate_deg_s']:.2f} deg/s; "
          f"wrote {out}/reference.{{csv,geojson,png}} and summary.json in {summary['total_s']:.2f} s")
    return 0


def dem_and_route(args: argparse.Namespace, out: Path):
    """``(dem, start, end)``: the DEM name/path and the route, defaults filled in."""
    from ppc_flight.terrain.jacksboro import DEFAULT_ROUTE

    if args.seed < 0:
        raise PPCInputError(f"--seed = {args.seed} is out of range: allowed [0, inf)")
    if (args.start is None) != (args.end is None):
        raise PPCInputError("give both --start LAT LON and --end LAT LON, or neither (default route)")
    dem = args.dem
    default = None
    if dem == "jacksboro":
        default = DEFAULT_ROUTE
    elif dem == "synthetic":
        from ppc_flight.terrain.synthetic import synthetic_terrain

        rng = np.random.default_rng(np.random.SeedSequence(args.seed))
        synth = synthetic_terrain(rng)
        dem = synth.to_geotiff(out / "synthetic_dem.tif")
        e_lo, e_hi, n_lo, n_hi = synth.extent_m
        mid = 0.5 * (n_lo + n_hi)
        lon, lat = synth.local_to_lonlat([e_lo + _SYNTHETIC_INSET_M, e_hi - _SYNTHETIC_INSET_M], [mid, mid])
        default = ((float(lat[0]), float(lon[0])), (float(lat[1]), float(lon[1])))
    if default is None and not Path(dem).is_file():
        raise PPCInputError(f"DEM file not found: {dem}")
    if args.start is not None:
        return dem, tuple(args.start), tuple(args.end)
    if default is None:
        raise PPCInputError(f"--dem {dem}: give --start LAT LON and --end LAT LON (a default route "
                            f"exists only for --dem jacksboro and --dem synthetic)")
    return dem, default[0], default[1]

