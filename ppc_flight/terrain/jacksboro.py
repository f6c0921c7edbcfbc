"""The embedded default DEM: matplotlib's Jacksboro fault sample, georeferenced correctly.

``matplotlib.cbook.get_sample_data("jacksboro_fault_dem.npz")`` holds a 344 x 403 int16 SRTM
3 arc-second grid (Jacksboro fault, Tennessee, 236-1076 m, no nodata) with keys ``xmin, xmax, ymin,
ymax, dx, dy``.  The y keys are misleading: ``ymin`` (36.7329) is the NORTH edge and ``ymax``
(36.4463) the SOUTH edge, ``xmin``/``xmax`` are the outer cell edges and row 0 is north.  The
correct georeference is therefore

    transform = rasterio.transform.from_origin(xmin, ymin, dx, dy),   CRS = EPSG:4326.

:func:`jacksboro_geotiff` writes that once as a GeoTIFF into the terrain cache (see
``terrain_data/README.md``) and returns its path; :func:`jacksboro_terrain` reads it through the
ordinary file path.

``DEFAULT_ROUTE`` is the documented default route: 30.2 km from north-west to south-east across
the Valley-and-Ridge strike (the ridges run south-west to north-east), meeting several ridges of
more than 100 m prominence, with a +-2 km corridor inside the DEM's valid (non-NaN) area.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import rasterio
from matplotlib import cbook

from ppc_flight.terrain.dem import Terrain, north_up_transform

#: default route ((start_lat, start_lon), (end_lat, end_lon)) in degrees
DEFAULT_ROUTE = ((36.709, -84.367), (36.471, -84.208))

_FILE = "jacksboro_fault_dem.tif"


def cache_dir() -> Path:
    """The terrain cache folder: ``$PPC_FLIGHT_TERRAIN_CACHE`` if set, else
    ``$XDG_CACHE_HOME/ppc-flight/terrain`` (``~/.cache/ppc-flight/terrain``), created on demand."""
    env = os.environ.get("PPC_FLIGHT_TERRAIN_CACHE")
    if env:
        path = Path(env)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        path = Path(base) / "ppc-flight" / "terrain"
    path.mkdir(parents=True, exist_ok=True)
    return path


def jacksboro_arrays() -> tuple[np.ndarray, object]:
    """``(elevation (344, 403) float64 with row 0 north, affine transform)`` in EPSG:4326."""
    d = cbook.get_sample_data("jacksboro_fault_dem.npz")
    z = np.asarray(d["elevation"], dtype=np.float64)
    transform = north_up_transform(float(d["xmin"]), float(d["ymin"]), float(d["dx"]), float(d["dy"]))
    return z, transform


def jacksboro_geotiff() -> Path:
    """Path of the cached EPSG:4326 GeoTIFF of the Jacksboro DEM, written on first use."""
    path = cache_dir() / _FILE
    if path.is_file():
        return path
    z, transform = jacksboro_arrays()
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.tif")
    with rasterio.open(tmp, "w", driver="GTiff", width=z.shape[1], height=z.shape[0], count=1,
                       dtype="int16", crs="EPSG:4326", transform=transform) as dst:
        dst.write(z.astype(np.int16), 1)
    os.replace(tmp, path)
    return path


def jacksboro_terrain(*, local_crs: object = None,
                      bounds_local: tuple[float, float, float, float] | None = None,
                      resolution_m: float = 90.0) -> Terrain:
    """The Jacksboro fault DEM on a ``resolution_m`` grid (default 90 m, UTM 16N), read from
    :func:`jacksboro_geotiff` like any DEM file."""
    return Terrain.from_file(jacksboro_geotiff(), local_crs=local_crs, bounds_local=bounds_local,
                             resolution_m=resolution_m)
