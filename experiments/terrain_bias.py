"""How far the planner's terrain surface lies above the source DEM, over the corridor of a route.

For each route (the F-16's default Jacksboro route, Zion at its native 3" and downsampled to 15"
with rasterio's average resampling, Big Tujunga at its native 30 m) and each working-grid scheme
(``resampling = bounded | max``), the surface minus the source at random points of the corridor
(the source bilinear in its own CRS: the truth) -- its median, p99, maximum and minimum (a
negative minimum would mean the surface cuts the terrain) -- with the grid's size and build time.

    python experiments/terrain_bias.py --out runs/terrain-bias [--points 200000] [--dems DIR]

Writes ``OUT/terrain_bias.json`` and prints a table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import rasterio
from rasterio.enums import Resampling

from ppc_flight.terrain.dem import transform_coords, utm_crs
from ppc_flight.terrain.jacksboro import DEFAULT_ROUTE
from ppc_flight.terrain.route import terrain_for_route
from ppc_flight.util.io import write_json_atomic

ZION_ROUTE = ((37.18, -113.18), (37.42, -112.92))
TUJUNGA_ROUTE = ((34.32, -118.3125), (34.32, -117.9864))


def downsampled(src_path: Path, factor: int, out: Path) -> Path:
    """``src_path`` averaged over ``factor x factor`` pixels (rasterio), written to ``out``."""
    with rasterio.open(src_path) as src:
        rows, cols = src.height // factor, src.width // factor
        z = src.read(1, out_shape=(rows, cols), resampling=Resampling.average).astype(np.float32)
        profile = src.profile | {"height": rows, "width": cols, "dtype": "float32",
                                 "nodata": None,
                                 "transform": src.transform * src.transform.scale(
                                     src.width / cols, src.height / rows)}
    with rasterio.open(out, "w", **profile) as dst:
        dst.write(z, 1)
    return out


def corridor_points(start, end, corridor_m: float, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """``n`` uniform points of the corridor (within ``corridor_m`` of the segment A-B) in the
    route's UTM zone."""
    (lat_a, lon_a), (lat_b, lon_b) = start, end
    local = utm_crs(0.5 * (lon_a + lon_b), 0.5 * (lat_a + lat_b))
    e, nn = transform_coords("EPSG:4326", local, [lon_a, lon_b], [lat_a, lat_b])
    a, b = np.array([e[0], nn[0]]), np.array([e[1], nn[1]])
    u = (b - a) / np.linalg.norm(b - a)
    v = np.array([-u[1], u[0]])
    s = rng.uniform(0.0, np.linalg.norm(b - a), n)
    w = rng.uniform(-corridor_m, corridor_m, n)
    p = a[None] + s[:, None] * u[None] + w[:, None] * v[None]
    return p[:, 0], p[:, 1]


def measure(name: str, dem, start, end, corridor_m: float, resampling: str, n: int) -> dict:
    t0 = time.perf_counter()
    terrain = terrain_for_route(dem, None, start, end, corridor_m, None, resampling)
    build_s = time.perf_counter() - t0
    e, nn = corridor_points(start, end, corridor_m, n, np.random.default_rng(0))
    excess = terrain.elevation_m(e, nn) - terrain.source_elevation_m(e, nn)
    excess = excess[np.isfinite(excess)]
    bound = terrain.bias_bound
    return {"route": name, "resampling": resampling, "cell_m": terrain.dx_m,
            "cells": int(terrain.elevation.size), "build_s": build_s, "points": int(excess.size),
            "median_m": float(np.median(excess)), "p99_m": float(np.quantile(excess, 0.99)),
            "max_m": float(excess.max()), "min_m": float(excess.min()),
            "bound_max_m": None if bound is None else float(np.nanmax(bound))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--dems", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "dems")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    zion = args.dems / "geocompy_srtm.tif"
    routes = [("Jacksboro 3\"", "jacksboro", DEFAULT_ROUTE[0], DEFAULT_ROUTE[1]),
              ("Zion 3\"", zion, *ZION_ROUTE),
              ("Zion 15\" (3\" averaged 5 x 5)", downsampled(zion, 5, args.out / "zion_15s.tif"),
               *ZION_ROUTE),
              ("Big Tujunga 30 m UTM", args.dems / "topotoolbox_srtm_bigtujunga30m_utm11.tif",
               *TUJUNGA_ROUTE)]
    rows = [measure(name, dem, a, b, 2000.0, r, args.points)
            for name, dem, a, b in routes for r in ("bounded", "max")]
    write_json_atomic(args.out / "terrain_bias.json", {"rows": rows})
    print("| route | scheme | cell m | cells | build s | median m | p99 m | max m | min m |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['route']} | {r['resampling']} | {r['cell_m']:.0f} | {r['cells']} | "
              f"{r['build_s']:.2f} | {r['median_m']:.2f} | {r['p99_m']:.1f} | {r['max_m']:.1f} | "
              f"{r['min_m']:.2g} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
