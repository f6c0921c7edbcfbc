"""The DEM of a route: resolve ``--dem`` (``jacksboro``, ``synthetic`` or a path), the local UTM
CRS of the route's centre and the corridor's bounding box, and load just that window.

Example
-------
>>> t = terrain_for_route("jacksboro", None, (36.709, -84.367), (36.471, -84.208), 2000.0)
>>> t.crs.to_epsg(), t.dx_m
(32616, 90.0)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rasterio.crs import CRS

from ppc_flight.errors import PPCInputError
from ppc_flight.terrain.dem import (Terrain, dem_footprint, footprint_contains, transform_coords,
                                    utm_crs)
from ppc_flight.terrain.jacksboro import jacksboro_geotiff

#: grid cells of margin around the corridor's bounding box
_MARGIN_CELLS = 3


def dem_path(dem: str) -> Path:
    """``jacksboro`` -> the cached embedded GeoTIFF; anything else is taken as a file path."""
    return jacksboro_geotiff() if dem == "jacksboro" else Path(dem)


def terrain_for_route(dem: str | Path, crs: object, start_latlon, end_latlon, corridor_m: float,
                      resolution_m: float | None = None) -> Terrain:
    """Load ``dem`` reprojected to the UTM zone of the route's centre, covering the corridor.

    Raises PPCInputError when the start or end lies outside the DEM (checked before any reading).

    ``resolution_m`` defaults to 90 m for ``jacksboro`` and to the file's native cell size otherwise.
    """
    (lat_a, lon_a), (lat_b, lon_b) = start_latlon, end_latlon
    for name, lat, lon in (("start", lat_a, lon_a), ("end", lat_b, lon_b)):
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            raise PPCInputError(f"{name} = ({lat}, {lon}) is not a valid LAT LON in degrees")
    path = dem_path(str(dem))
    src_crs, src_bounds, native_m = dem_footprint(path, crs)
    inside = footprint_contains(src_crs, src_bounds, [lon_a, lon_b], [lat_a, lat_b])
    for name, lat, lon, ok in (("start", lat_a, lon_a, inside[0]), ("end", lat_b, lon_b, inside[1])):
        if not ok:
            raise PPCInputError(f"{name} (lat {lat}, lon {lon}) is outside the DEM {path} "
                                f"(bounds {tuple(round(b, 5) for b in src_bounds)} in {src_crs})")
    local = utm_crs(0.5 * (lon_a + lon_b), 0.5 * (lat_a + lat_b))
    e, n = transform_coords(CRS.from_epsg(4326), local, [lon_a, lon_b], [lat_a, lat_b])
    u = np.array([e[1] - e[0], n[1] - n[0]])
    length = float(np.hypot(*u))
    v = np.array([-u[1], u[0]]) / length if length > 0.0 else np.zeros(2)
    corners = np.array([[e[i] + s * corridor_m * v[0], n[i] + s * corridor_m * v[1]]
                        for i in (0, 1) for s in (-1.0, 1.0)])
    if resolution_m is None and str(dem) == "jacksboro":
        resolution_m = 90.0
    margin = _MARGIN_CELLS * (resolution_m or native_m)
    bounds = (corners[:, 0].min() - margin, corners[:, 1].min() - margin,
              corners[:, 0].max() + margin, corners[:, 1].max() + margin)
    return Terrain.from_file(path, crs, local_crs=local, bounds_local=bounds,
                             resolution_m=resolution_m)
