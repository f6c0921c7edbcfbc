"""The DEM and route options shared by ``terrain-ref`` and ``fly``, and their
:class:`~ppc_flight.terrain.route.RouteSpec`."""

from __future__ import annotations

import argparse

from ppc_flight.commands.options import number


def add_route_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--dem", default="jacksboro",
                        help="'jacksboro' (embedded, default), 'synthetic', or a raster file GDAL reads")
    parser.add_argument("--crs", default=None,
                        help="CRS of the DEM file when it has none (or to override it), e.g. EPSG:4326")
    parser.add_argument("--start", nargs=2, type=number("--start"), metavar=("LAT", "LON"),
                        help="start point (deg); default: the DEM's default route")
    parser.add_argument("--end", nargs=2, type=number("--end"), metavar=("LAT", "LON"),
                        help="end point (deg); default: the DEM's default route")
    parser.add_argument("--corridor-m", type=number("--corridor-m"), default=2000.0,
                        help="maximum lateral deviation from the straight line (m, default 2000)")
    parser.add_argument("--turn-rate-deg-s", type=number("--turn-rate-deg-s"), default=10.0,
                        help="maximum turn rate (deg/s, default 10)")
    parser.add_argument("--clearance-m", type=number("--clearance-m"), default=50.0,
                        help="minimum height above ground (m, default 50)")
    parser.add_argument("--max-climb-deg", type=number("--max-climb-deg"), default=15.0,
                        help="maximum climb angle (deg, default 15)")
    parser.add_argument("--max-dive-deg", type=number("--max-dive-deg"), default=None,
                        help="maximum dive angle (deg, default: --max-climb-deg)")
    parser.add_argument("--max-pull-g", type=number("--max-pull-g", lo=0.1, hi=9.0), default=3.0,
                        help="largest pull-up of the reference, g over 1 g (default 3)")
    parser.add_argument("--max-push-g", type=number("--max-push-g", lo=-5.0, hi=-0.1),
                        default=-1.5, help="largest push-over of the reference, g below 1 g "
                                           "(negative, default -1.5)")
    parser.add_argument("--resolution-m", type=number("--resolution-m"), default=None,
                        help="working grid cell size (m; default 30 for jacksboro, a third of the "
                             "native cell for a resampled DEM, halved while the planner surface's "
                             "bias is too large, native for a DEM in the route's UTM zone)")
    parser.add_argument("--resampling", choices=("bounded", "max", "bilinear"), default="bounded",
                        help="the planner's terrain surface: 'bounded' (the source at the nodes "
                             "plus one offset per cell: never below the source, bias bounded; "
                             "default), 'max' (each node the source's maximum around it: biased "
                             "by slope x cell) or 'bilinear' (unbiased, cuts peaks)")


def route_spec(args: argparse.Namespace):
    """The validated RouteSpec of the options of :func:`add_route_arguments` and ``--seed``."""
    from ppc_flight.errors import PPCInputError
    from ppc_flight.terrain.route import RouteSpec

    if (args.start is None) != (args.end is None):
        raise PPCInputError("give both --start LAT LON and --end LAT LON, or neither (default route)")
    return RouteSpec(dem=args.dem, crs=args.crs,
                     start_latlon=None if args.start is None else tuple(args.start),
                     end_latlon=None if args.end is None else tuple(args.end),
                     corridor_m=args.corridor_m, turn_rate_deg_s=args.turn_rate_deg_s,
                     clearance_m=args.clearance_m, max_climb_deg=args.max_climb_deg,
                     max_dive_deg=args.max_dive_deg, max_pull_g=args.max_pull_g,
                     max_push_g=args.max_push_g, resolution_m=args.resolution_m,
                     resampling=args.resampling, seed=args.seed)
