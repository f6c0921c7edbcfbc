"""Synthetic DEM rasters that the tests write themselves, with surfaces known in closed form.

Each :class:`RasterCase` stands in for one real DEM of ``../shared/dems/SOURCES.md`` (same CRS
kind, dtype, nodata value and hemisphere, a smaller extent) so that every behaviour the real-DEM
tests check also runs on a fresh clone.  Two surfaces, both functions of the SOURCE coordinates
``(x, y)`` (lon/lat in degrees or east/north in metres):

- ``plane``: ``base + a * col + b * row`` at cell centres (``row`` counts from the north edge), an
  integer at every centre, so that integer dtypes store it exactly; it is linear in ``(x, y)``, so
  bilinear resampling reproduces it and the expected height at any point is ``case.plane(x, y)``.
- ``noise``: the plane plus seeded integer noise per cell, for "copied exactly, not resampled".
- ``ridges``: the plane plus sharp (triangular) ridges across the case's route, each with a saddle
  off the straight line, so that a terrain-following reference has reason to leave the line.
- ``spikes``: the plane plus single-cell spikes and one-cell-wide ridges (relief at the scale of a
  cell, which resampling cuts).

Nodata is a block of source cells set to the case's nodata value (present in the data, so that the
NaN conversion is really exercised).  ``write`` produces a GeoTIFF, an Erdas Imagine (HFA) file or
a netCDF (CF, written by GDAL's CreateCopy: rasterio refuses netCDF in ``"w"`` mode; it stores the
rows bottom-up, which exercises the row order too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import rasterio
import rasterio.shutil
import rasterio.warp
from rasterio.crs import CRS
from rasterio.transform import Affine

WGS84 = CRS.from_epsg(4326)

#: file suffix of each driver the tests write
SUFFIX = {"GTiff": ".tif", "HFA": ".img", "netCDF": ".nc"}


def _has_driver(name: str) -> bool:
    with rasterio.Env() as env:
        return name in env.drivers()


_NO_NETCDF = "this rasterio's GDAL has no netCDF driver; the HFA cases cover a second format"

#: parameters for "every format": netCDF skips, saying why, where this GDAL lacks the driver
DRIVERS = [
    "GTiff",
    "HFA",
    pytest.param("netCDF", marks=pytest.mark.skipif(not _has_driver("netCDF"), reason=_NO_NETCDF)),
]

#: the second format of the reference tests: netCDF, else (see _NO_NETCDF) HFA
SECOND_FORMAT = "netCDF" if _has_driver("netCDF") else "HFA"


def pixel(transform: Affine, x, y) -> tuple[np.ndarray, np.ndarray]:
    """Fractional ``(row, col)`` of coordinates ``x, y`` in a north-up raster of ``transform``,
    cell centres at integers."""
    return ((np.asarray(y, dtype=float) - transform.f) / transform.e - 0.5,
            (np.asarray(x, dtype=float) - transform.c) / transform.a - 0.5)


@dataclass(frozen=True)
class RasterCase:
    """One synthetic DEM: ``shape = (ny, nx)`` cells of ``cell`` source units, centred on
    ``(lat0, lon0)``, ``dtype`` with ``nodata``; ``utm_epsg`` is the local CRS a loader must pick.

    ``route`` ((lat, lon), (lat, lon)) and ``corridor_m`` mirror the real-DEM reference test.
    """

    name: str
    crs: str
    lat0: float
    lon0: float
    cell: float
    shape: tuple[int, int]
    dtype: str
    nodata: float
    utm_epsg: int
    base: float
    slope: tuple[int, int]          # (a per column, b per row) in metres, integers
    route: tuple[tuple[float, float], tuple[float, float]]
    corridor_m: float
    driver: str = "GTiff"            # the format of the reference tests' file

    # ------------------------------------------------------------------ geometry
    @property
    def transform(self) -> Affine:
        """North-up affine transform, the raster centred on ``(lon0, lat0)``."""
        x, y = rasterio.warp.transform(WGS84, CRS.from_user_input(self.crs), [self.lon0], [self.lat0])
        ny, nx = self.shape
        return Affine(self.cell, 0.0, x[0] - 0.5 * nx * self.cell,
                      0.0, -self.cell, y[0] + 0.5 * ny * self.cell)

    def pixel(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Fractional ``(row, col)`` of source coordinates; cell centres are at integers."""
        return pixel(self.transform, x, y)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Source coordinates ``(x, y)`` of the cell centres, ``(ny, nx)`` each, row 0 north."""
        t = self.transform
        ny, nx = self.shape
        return np.meshgrid(t.c + self.cell * (np.arange(nx) + 0.5),
                           t.f - self.cell * (np.arange(ny) + 0.5))

    # ------------------------------------------------------------------ surfaces
    def plane(self, x, y) -> np.ndarray:
        """The planar surface (m) at source coordinates: linear, integer at cell centres."""
        row, col = self.pixel(x, y)
        return self.base + self.slope[0] * col + self.slope[1] * row

    def noise(self, x, y) -> np.ndarray:
        """The plane plus seeded integer noise of 0-49 m per cell (``x, y`` the cell centres): any
        resampling would change it, so only exact cell copies reproduce it."""
        rng = np.random.default_rng(np.random.SeedSequence(7))
        return self.plane(x, y) + rng.integers(0, 50, np.shape(x))

    def ridges(self, x, y) -> np.ndarray:
        """The plane plus three 150 m triangular ridges across the route, each with a saddle
        (down to 30 m) beside the line, alternately left and right of it."""
        lon, lat = rasterio.warp.transform(CRS.from_user_input(self.crs), WGS84,
                                           np.ravel(x), np.ravel(y))
        (lat_a, lon_a), (lat_b, lon_b) = self.route
        k = 111_320.0 * math.cos(math.radians(0.5 * (lat_a + lat_b)))
        u = np.array([(lon_b - lon_a) * k, (lat_b - lat_a) * 111_320.0])
        length = float(np.hypot(*u))
        u /= length
        de, dn = (np.asarray(lon) - lon_a) * k, (np.asarray(lat) - lat_a) * 111_320.0
        along, across = de * u[0] + dn * u[1], -de * u[1] + dn * u[0]
        z = np.zeros_like(along)
        for i, frac in enumerate((0.25, 0.5, 0.72)):        # not symmetric: a flip shows
            saddle = (0.5 if i % 2 else -0.5) * self.corridor_m
            height = 150.0 - 120.0 * np.exp(-(((across - saddle) / (0.2 * self.corridor_m)) ** 2))
            z += height * np.maximum(0.0, 1.0 - np.abs(along - frac * length) / (0.06 * length))
        return self.plane(x, y) + z.reshape(np.shape(x))

    def spikes(self, x, y) -> np.ndarray:
        """The plane plus sharp relief at the scale of one cell (``x, y`` the cell centres): a
        120 m single-cell spike every 5 cells in both directions (staggered by row) and a one-cell
        wide 80 m ridge along every 9th column.  Bilinear resampling at the native cell size
        cuts all of them (their crests fall between working cell centres)."""
        row, col = (np.rint(v).astype(int) for v in self.pixel(x, y))
        spike = ((row % 5) == 0) & (((col + 2 * (row // 5)) % 5) == 0)
        return self.plane(x, y) + 120.0 * spike + 80.0 * ((col % 9) == 4)

    def sample(self, z: np.ndarray, x, y) -> np.ndarray:
        """Bilinear height of the stored grid ``z`` (row 0 north) at source coordinates ``x, y``,
        in the source CRS (scipy; NaN off the cell centres' hull): the source DEM as the truth."""
        from scipy.interpolate import RegularGridInterpolator
        ny, nx = z.shape
        f = RegularGridInterpolator((np.arange(ny), np.arange(nx)), z.astype(float),
                                    bounds_error=False, fill_value=np.nan)
        row, col = self.pixel(x, y)
        return f(np.column_stack([np.ravel(row), np.ravel(col)])).reshape(np.shape(row))

    # ------------------------------------------------------------------ files
    def grid(self, surface: str = "plane", hole=None) -> np.ndarray:
        """The stored ``(ny, nx)`` array (row 0 north) in ``dtype``; ``hole = (r0, r1, c0, c1)``
        source rows ``r0:r1`` and columns ``c0:c1`` set to ``nodata``."""
        z = np.rint(getattr(self, surface)(*self.centres()))
        if hole is not None:
            r0, r1, c0, c1 = hole
            z[r0:r1, c0:c1] = self.nodata
        return z.astype(self.dtype)

    def write(self, path: Path, surface: str = "plane", hole=None, driver: str | None = None) -> Path:
        """Write :meth:`grid` as a raster of ``driver`` (default: the case's) at ``path`` + suffix."""
        driver = driver or self.driver
        z = self.grid(surface, hole)
        path = Path(path).with_suffix(SUFFIX[driver])
        direct = path if driver != "netCDF" else path.with_suffix(".src.tif")
        with rasterio.open(direct, "w", driver="GTiff" if driver == "netCDF" else driver,
                           width=z.shape[1], height=z.shape[0], count=1, dtype=self.dtype,
                           crs=self.crs, transform=self.transform, nodata=self.nodata) as dst:
            dst.write(z, 1)
        if driver == "netCDF":
            rasterio.shutil.copy(direct, path, driver="netCDF")
            direct.unlink()
        return path

    def hole_at(self, lat: float, lon: float, half: int = 2) -> tuple[int, int, int, int]:
        """A ``(2 half + 1)``-cell square hole centred on the source cell containing a point."""
        x, y = rasterio.warp.transform(WGS84, CRS.from_user_input(self.crs), [lon], [lat])
        row, col = (int(round(float(v))) for v in self.pixel(x[0], y[0]))
        return row - half, row + half + 1, col - half, col + half + 1


def _case(name, route, **kwargs) -> RasterCase:
    """A case centred on the midpoint of its route."""
    (lat_a, lon_a), (lat_b, lon_b) = route
    return RasterCase(name=name, lat0=0.5 * (lat_a + lat_b), lon0=0.5 * (lon_a + lon_b),
                      route=route, **kwargs)


#: one case per real DEM of SOURCES.md, in its order
CASES = [
    # Big Tujunga: projected UTM 11N GeoTIFF, 30 m, int16, nodata 32767; a west-east route
    _case("utm11n_int16", ((34.32, -118.20), (34.32, -118.12)), crs="EPSG:32611", cell=30.0,
          shape=(160, 300), dtype="int16", nodata=32767, utm_epsg=32611, base=600.0, slope=(2, 3),
          corridor_m=1500.0),
    # Zion: geographic EPSG:4326 uint16, 3", nodata 65535; a south-north route
    _case("geo_uint16", ((37.27, -113.046), (37.33, -113.046)), crs="EPSG:4326", cell=1 / 1200,
          shape=(96, 84), dtype="uint16", nodata=65535, utm_epsg=32612, base=1100.0, slope=(3, -2),
          corridor_m=1500.0),
    # Fort Worth: geographic int16, 3", nodata -32768; the reference tests read it as netCDF
    _case("geo_int16", ((32.64, -97.33), (32.70, -97.33)), crs="EPSG:4326", cell=1 / 1200,
          shape=(96, 80), dtype="int16", nodata=-32768, utm_epsg=32614, base=150.0, slope=(1, -1),
          corridor_m=1500.0, driver=SECOND_FORMAT),
    # Mongon, Peru: small projected UTM 17S float32, 30.85 m, NaN nodata, netCDF; 500 m corridor
    _case("utm17s_float32", ((-9.648, -78.2993), (-9.626, -78.2993)), crs="EPSG:32717",
          cell=30.85, shape=(117, 117), dtype="float32", nodata=float("nan"), utm_epsg=32717,
          base=400.0, slope=(4, -3), corridor_m=500.0, driver=SECOND_FORMAT),
]

CASE_IDS = [c.name for c in CASES]
