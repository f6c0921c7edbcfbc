"""A DEM on a local metric grid: loading (rasterio), reprojection to UTM, sampling, lat/lon.

:class:`Terrain` holds a float64 elevation grid in a local metric CRS (by default the UTM zone of
the area of interest) with the convention of :mod:`ppc_flight.terrain.sampling`:

    elevation[i, j] is the height (m) at east = x0_m + j * dx_m, north = y0_m + i * dy_m

(cell centres, row 0 is the SOUTH edge, dx_m and dy_m > 0), NaN where the DEM has no data, and
one offset per cell (``offsets`` ``(ny - 1, nx - 1)``, zero unless the grid was built with
``resampling="bounded"``).  Heights between cell centres are bilinear plus the cell's offset
(:func:`~ppc_flight.terrain.sampling.surface_elevation`): the planner's surface, ``surface_args()``;
the numba kernels in :mod:`~ppc_flight.terrain.sampling` take ``(terrain.elevation, terrain.x0_m,
terrain.y0_m, terrain.dx_m, terrain.dy_m, east, north)`` (``grid_args()``, the nodes alone).  The
truth is the source raster (:attr:`Terrain.source_dem`, :meth:`Terrain.source_elevation_m`).

Any raster GDAL reads is accepted; its CRS comes from the file or from an explicit override
(``crs=``, e.g. ``"EPSG:4326"``).  The needed window is reprojected with ``rasterio.warp.reproject``
(bilinear) to square cells of ``resolution_m``.

Example
-------
>>> import numpy as np
>>> t = Terrain.from_array(np.array([[100.0, 110.0], [120.0, 130.0]]), dx_m=90.0)
>>> float(t.elevation_m(t.x0_m + 45.0, t.y0_m + 45.0))
115.0
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rasterio
import rasterio.errors
import rasterio.warp
import rasterio.windows
from rasterio.crs import CRS
from rasterio.enums import Resampling
from rasterio.io import MemoryFile
from rasterio.transform import Affine

from ppc_flight.errors import PPCInputError
from ppc_flight.terrain.sampling import sample_gradient, sample_surface
from ppc_flight.terrain.source import SourceDem, bounded_grid, support_max_grid
from ppc_flight.util.io import atomic_file

#: largest reprojected grid (cells) that from_file will allocate (8 bytes each: 400 MB)
MAX_CELLS = 50_000_000

#: working-grid resampling methods of :meth:`Terrain.from_file`
RESAMPLING = ("bounded", "max", "bilinear")

#: metres per degree of latitude (WGS84 mean), used only to pick a default grid resolution
_M_PER_DEG = 111_320.0


def utm_crs(lon_deg: float, lat_deg: float) -> CRS:
    """The WGS84 UTM zone CRS (EPSG:326zz north, 327zz south) containing ``(lon_deg, lat_deg)``."""
    zone = int(math.floor((lon_deg + 180.0) / 6.0)) % 60 + 1
    return CRS.from_epsg((32600 if lat_deg >= 0.0 else 32700) + zone)


def parse_crs(crs: object, what: str = "crs") -> CRS:
    """A rasterio CRS from ``"EPSG:4326"``, ``4326``, a WKT/PROJ string or a CRS; PPCInputError if invalid."""
    if isinstance(crs, CRS):
        return crs
    try:
        return CRS.from_user_input(f"EPSG:{crs}" if isinstance(crs, int) else crs)
    except (rasterio.errors.CRSError, TypeError, ValueError) as e:
        raise PPCInputError(f"{what} = {crs!r} is not a valid CRS (use e.g. EPSG:4326 or "
                            f"EPSG:32616): {e}") from None


@dataclass(frozen=True, eq=False)
class Terrain:
    """Elevation grid ``(ny, nx)`` float64 (m, NaN = nodata) in the metric CRS ``crs``, with the
    per-cell ``offsets`` ``(ny - 1, nx - 1)`` of the planner's surface (None: zero) and, where the
    grid bounds the source, ``bias_bound`` ``(ny - 1, nx - 1)``: each cell's bound of the surface's
    excess over the source (m; None where not computed).

    ``source_crs`` / ``source_bounds`` (left, bottom, right, top in ``source_crs``) describe the
    file it came from, so that :meth:`covers_lonlat` can tell "outside the DEM" from "nodata".
    """

    elevation: np.ndarray
    x0_m: float
    y0_m: float
    dx_m: float
    dy_m: float
    crs: CRS
    source: str = "array"
    source_crs: CRS | None = field(default=None, repr=False)
    source_bounds: tuple[float, float, float, float] | None = field(default=None, repr=False)
    source_dem: SourceDem | None = field(default=None, repr=False)
    offsets: np.ndarray | None = field(default=None, repr=False)
    bias_bound: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        z = np.ascontiguousarray(self.elevation, dtype=np.float64)
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 2:
            raise PPCInputError(f"terrain elevation must be a 2-D grid of at least 2 x 2 cells, "
                                f"got shape {np.shape(self.elevation)}")
        if not (self.dx_m > 0.0 and self.dy_m > 0.0):
            raise PPCInputError(f"terrain cell size must be positive, got dx_m = {self.dx_m}, "
                                f"dy_m = {self.dy_m}")
        if not self.crs.is_projected:
            raise PPCInputError(f"terrain CRS must be metric (projected), got {self.crs}")
        z.setflags(write=False)
        object.__setattr__(self, "elevation", z)
        cells = (z.shape[0] - 1, z.shape[1] - 1)
        offsets = (np.zeros(cells) if self.offsets is None
                   else np.ascontiguousarray(self.offsets, dtype=np.float64))
        if offsets.shape != cells:
            raise PPCInputError(f"terrain offsets must be one per cell {cells}, got shape "
                                f"{offsets.shape}")
        offsets.setflags(write=False)
        object.__setattr__(self, "offsets", offsets)
        for name in ("x0_m", "y0_m", "dx_m", "dy_m"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if self.source_dem is None:              # built in memory: the working grid is the source
            object.__setattr__(self, "source_dem", SourceDem.from_terrain(self))

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return self.elevation.shape

    @property
    def east_axis_m(self) -> np.ndarray:
        """Cell-centre eastings ``(nx,)`` (m)."""
        return self.x0_m + self.dx_m * np.arange(self.shape[1])

    @property
    def north_axis_m(self) -> np.ndarray:
        """Cell-centre northings ``(ny,)`` (m), south to north."""
        return self.y0_m + self.dy_m * np.arange(self.shape[0])

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(east_min, east_max, north_min, north_max)`` of the cell centres (m)."""
        ny, nx = self.shape
        return (self.x0_m, self.x0_m + (nx - 1) * self.dx_m,
                self.y0_m, self.y0_m + (ny - 1) * self.dy_m)

    def grid_args(self) -> tuple:
        """``(elevation, x0_m, y0_m, dx_m, dy_m)``: the leading arguments of the numba samplers of
        the nodes' bilinear surface."""
        return self.elevation, self.x0_m, self.y0_m, self.dx_m, self.dy_m

    def surface_args(self) -> tuple:
        """``(elevation, offsets, x0_m, y0_m, dx_m, dy_m)``: the leading arguments of
        :func:`~ppc_flight.terrain.sampling.surface_elevation`, the planner's surface."""
        return self.elevation, self.offsets, self.x0_m, self.y0_m, self.dx_m, self.dy_m

    # ------------------------------------------------------------------ sampling
    def elevation_m(self, east_m, north_m) -> np.ndarray:
        """The working surface (m) at points (broadcast arrays, m): bilinear plus the cell's
        offset; NaN outside the grid or on nodata."""
        e, n = np.broadcast_arrays(np.asarray(east_m, dtype=np.float64),
                                   np.asarray(north_m, dtype=np.float64))
        out = sample_surface(*self.surface_args(), e.ravel(), n.ravel())
        return out.reshape(e.shape)

    def source_elevation_m(self, east_m, north_m) -> np.ndarray:
        """The SOURCE DEM's elevation (m) at working-CRS points (broadcast arrays, m): bilinear in
        the source raster's own CRS (:class:`~ppc_flight.terrain.source.SourceDem`), NaN off the
        raster or on nodata.  The truth against which clearance and AGL are reported; for terrain
        from an array it equals :meth:`elevation_m`."""
        e, n = np.broadcast_arrays(np.asarray(east_m, dtype=np.float64),
                                   np.asarray(north_m, dtype=np.float64))
        return self.source_dem.elevation_m(e.ravel(), n.ravel()).reshape(e.shape)

    def gradient(self, east_m, north_m) -> tuple[np.ndarray, np.ndarray]:
        """``(dz/deast, dz/dnorth)`` (m/m) of the bilinear surface at points (broadcast arrays)."""
        e, n = np.broadcast_arrays(np.asarray(east_m, dtype=np.float64),
                                   np.asarray(north_m, dtype=np.float64))
        g = sample_gradient(*self.grid_args(), e.ravel(), n.ravel())
        return g[:, 0].reshape(e.shape), g[:, 1].reshape(e.shape)

    # ------------------------------------------------------------------ coordinates
    def lonlat_to_local(self, lon_deg, lat_deg) -> tuple[np.ndarray, np.ndarray]:
        """WGS84 (EPSG:4326) longitude/latitude (deg) -> local ``(east_m, north_m)``."""
        return transform_coords(CRS.from_epsg(4326), self.crs, lon_deg, lat_deg)

    def local_to_lonlat(self, east_m, north_m) -> tuple[np.ndarray, np.ndarray]:
        """Local ``(east_m, north_m)`` -> WGS84 ``(lon_deg, lat_deg)``."""
        return transform_coords(self.crs, CRS.from_epsg(4326), east_m, north_m)

    def grid_convergence_rad(self, east_m, north_m) -> np.ndarray:
        """Angle (rad) from true north to grid north, clockwise positive, at local points.

        A grid heading ``psi`` (clockwise from grid north, as in :class:`Reference
        <ppc_flight.terrain.reference.Reference>`) is the true heading ``psi + convergence``
        (about +1.6 deg over the Jacksboro DEM, east of UTM 16N's central meridian).
        """
        e, n = np.broadcast_arrays(np.asarray(east_m, dtype=np.float64),
                                   np.asarray(north_m, dtype=np.float64))
        lon, lat = self.local_to_lonlat(e, n)
        e2, n2 = self.lonlat_to_local(lon, lat + 1e-4)
        return -np.arctan2(e2 - e, n2 - n)

    def covers_lonlat(self, lon_deg, lat_deg) -> np.ndarray:
        """Whether points lie inside the source DEM's extent (the grid's, for array terrain)."""
        if self.source_crs is None or self.source_bounds is None:
            e_lo, e_hi, n_lo, n_hi = self.extent_m
            return footprint_contains(self.crs, (e_lo, n_lo, e_hi, n_hi), lon_deg, lat_deg)
        return footprint_contains(self.source_crs, self.source_bounds, lon_deg, lat_deg)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_array(cls, elevation_m, dx_m: float, dy_m: float | None = None, *,
                   x0_m: float = 500_000.0, y0_m: float = 4_000_000.0,
                   crs: object = "EPSG:32631", source: str = "array") -> "Terrain":
        """Terrain from a ``(ny, nx)`` array whose row 0 is SOUTH (e.g. flat or synthetic terrain).

        The defaults put the south-west cell centre at 500 km E, 4000 km N of UTM zone 31N
        (about 3 deg E, 36 deg N), so that lat/lon conversions work for synthetic terrain.
        """
        return cls(np.asarray(elevation_m, dtype=np.float64), x0_m, y0_m, dx_m,
                   dx_m if dy_m is None else dy_m, parse_crs(crs), source)

    @classmethod
    def from_file(cls, path: str | Path, crs: object = None, *, local_crs: object = None,
                  bounds_local: tuple[float, float, float, float] | None = None,
                  resolution_m: float | None = None, resampling: str = "bilinear") -> "Terrain":
        """Read band 1 of a GDAL raster and reproject it to a metric grid.

        ``crs`` overrides (or supplies) the file's CRS.  ``local_crs`` is the target metric CRS
        (default: UTM zone of the centre of ``bounds_local`` or of the DEM).  ``bounds_local``
        ``(east_min, north_min, east_max, north_max)`` in ``local_crs`` limits the grid to an area of
        interest (default: the whole DEM; an area outside the DEM gives an all-NaN grid).
        ``resolution_m`` is the square cell size (default: the DEM's native cell size in metres,
        geometric mean of x and y).  Nodata becomes NaN.  Raises PPCInputError for a
        missing/unreadable file, a missing CRS, a grid over :data:`MAX_CELLS` or an empty result.

        ``resampling`` is ``"bounded"`` (the source at the nodes and one offset per cell,
        :func:`~ppc_flight.terrain.source.bounded_grid`: the surface bounds the source from above
        with a bias bounded by the source's interpolation error), ``"max"`` (each node the maximum
        of the source surface over its 2 x 2 working cells,
        :func:`~ppc_flight.terrain.source.support_max_grid`: bounds it too, biased by slope x cell)
        or ``"bilinear"`` (``rasterio.warp.reproject``; it cuts peaks that fall between working
        cell centres).  A DEM already in ``local_crs`` at its own cell size is copied either way.  The source pixels read are kept as
        :attr:`source_dem` (:class:`~ppc_flight.terrain.source.SourceDem`), the truth.
        """
        if resampling not in RESAMPLING:
            raise PPCInputError(f"resampling = {resampling!r} is not one of {RESAMPLING}")
        path = Path(path)
        with open_dem(path, crs) as (src, src_crs):
            if local_crs is None and bounds_local is not None:
                raise PPCInputError("bounds_local needs local_crs")
            src_bounds = tuple(src.bounds)
            if local_crs is None:
                lon, lat = transform_coords(src_crs, CRS.from_epsg(4326),
                                            0.5 * (src_bounds[0] + src_bounds[2]),
                                            0.5 * (src_bounds[1] + src_bounds[3]))
                local_crs = utm_crs(float(lon), float(lat))
            dst_crs = parse_crs(local_crs, "local_crs")
            native_m = _native_resolution_m(src, src_crs)
            if resolution_m is None:
                resolution_m = native_m
            if not (resolution_m > 0.0):
                raise PPCInputError(f"resolution_m = {resolution_m} must be > 0")
            whole_dem = bounds_local is None
            if whole_dem:
                bounds_local = rasterio.warp.transform_bounds(src_crs, dst_crs, *src_bounds,
                                                              densify_pts=21)
            res = float(resolution_m)
            # same CRS and cell size: keep the source's cell centres (no resampling blur)
            aligned = (dst_crs == src_crs and abs(src.res[0] - res) <= 1e-9 * res
                       and abs(src.res[1] - res) <= 1e-9 * res)
            ox, oy = (src.transform.c, src.transform.f) if aligned else (0.0, 0.0)
            e_lo, n_lo, e_hi, n_hi = bounds_local
            west = ox + math.floor((e_lo - ox) / res + 1e-9) * res
            north = oy + math.ceil((n_hi - oy) / res - 1e-9) * res
            nx = max(2, int(math.ceil((e_hi - west) / res - 1e-9)))
            ny = max(2, int(math.ceil((north - n_lo) / res - 1e-9)))
            if nx * ny > MAX_CELLS:
                raise PPCInputError(f"the requested area of DEM {path} is {nx * res / 1000:.0f} x "
                                    f"{ny * res / 1000:.0f} km at {res:g} m = {nx * ny} cells, "
                                    f"more than {MAX_CELLS}; use a coarser resolution or a "
                                    f"shorter route")
            try:
                z_src, src_transform = _read_window(src, src_crs, dst_crs, bounds_local)
            except rasterio.errors.RasterioError as e:
                raise PPCInputError(f"DEM file {path} could not be read (corrupt?): {e}") from None
        source = SourceDem.from_raster(z_src if z_src.size else np.full((2, 2), np.nan),
                                       src_transform, src_crs, dst_crs, str(path), native_m)
        dst = np.full((ny, nx), np.nan)
        offsets = bias = None
        if z_src.size and resampling == "bounded" and not aligned:
            nodes, offsets, bias = bounded_grid(source, west + 0.5 * res, north - (ny - 0.5) * res,
                                                res, res, (ny, nx))
            dst = nodes[::-1]
        elif z_src.size and resampling == "max" and not aligned:
            dst = support_max_grid(source, west + 0.5 * res, north - (ny - 0.5) * res, res, res,
                                   (ny, nx))[::-1]
        elif z_src.size:
            rasterio.warp.reproject(z_src, dst, src_transform=src_transform, src_crs=src_crs,
                                    dst_transform=north_up_transform(west, north, res, res),
                                    dst_crs=dst_crs, src_nodata=np.nan, dst_nodata=np.nan,
                                    resampling=Resampling.bilinear)
        if whole_dem and not np.isfinite(dst).any():
            raise PPCInputError(f"DEM file {path} has no valid elevation in the requested area "
                                f"(local bounds {tuple(round(b) for b in bounds_local)} in {dst_crs})")
        return cls(dst[::-1], west + 0.5 * res, north - (ny - 0.5) * res, res, res, dst_crs,
                   source=str(path), source_crs=src_crs, source_bounds=src_bounds,
                   source_dem=source, offsets=offsets, bias_bound=bias)

    # ------------------------------------------------------------------ output
    def to_geotiff(self, path: str | Path) -> Path:
        """Write the grid as a north-up float32 GeoTIFF (nodata NaN) in ``crs``, atomically (the
        folder is created if needed); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        ny, nx = self.shape
        transform = north_up_transform(self.x0_m - 0.5 * self.dx_m, self.y0_m + (ny - 0.5) * self.dy_m,
                                       self.dx_m, self.dy_m)
        with MemoryFile() as mem:
            with mem.open(driver="GTiff", width=nx, height=ny, count=1, dtype="float32",
                          crs=self.crs, transform=transform, nodata=np.nan) as dst:
                dst.write(self.elevation[::-1].astype(np.float32), 1)
            with atomic_file(path, "wb") as fh:
                fh.write(mem.read())
        return path


@contextmanager
def open_dem(path: Path, crs: object = None):
    """Open a raster: yields ``(dataset, crs)``, the CRS from ``crs`` (override) or the file.

    PPCInputError for a missing or unreadable file, a file without bands, or no CRS at all.
    """
    if not path.is_file():
        raise PPCInputError(f"DEM file not found: {path}")
    try:
        src = rasterio.open(path)
    except rasterio.errors.RasterioIOError as e:
        raise PPCInputError(f"DEM file {path} is not a raster that GDAL can read: {e}") from None
    with src:
        src_crs = parse_crs(crs, "--crs") if crs is not None else src.crs
        if src_crs is None:
            raise PPCInputError(f"DEM file {path} has no CRS; give one explicitly "
                                f"(--crs EPSG:4326 for lat/lon grids, or its UTM EPSG code)")
        if src.count < 1:
            raise PPCInputError(f"DEM file {path} has no raster band")
        yield src, src_crs


def dem_footprint(path: str | Path, crs: object = None
                  ) -> tuple[CRS, tuple[float, float, float, float], float]:
    """``(crs, (left, bottom, right, top), native cell size in m)`` of a raster file, without
    reading its pixels."""
    with open_dem(Path(path), crs) as (src, src_crs):
        return src_crs, tuple(src.bounds), _native_resolution_m(src, src_crs)


def footprint_contains(src_crs: CRS, bounds, lon_deg, lat_deg) -> np.ndarray:
    """Whether WGS84 points lie inside ``bounds`` (left, bottom, right, top) of CRS ``src_crs``."""
    x, y = transform_coords(CRS.from_epsg(4326), src_crs, lon_deg, lat_deg)
    return (x >= bounds[0]) & (x <= bounds[2]) & (y >= bounds[1]) & (y <= bounds[3])


def north_up_transform(west: float, north: float, dx: float, dy: float) -> Affine:
    """The affine transform of a north-up raster (same as ``rasterio.transform.from_origin``)."""
    return Affine(dx, 0.0, west, 0.0, -dy, north)


def transform_coords(src: CRS, dst: CRS, x, y) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates from CRS ``src`` to ``dst`` (x = lon or east, y = lat or north), shapes kept."""
    xa, ya = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    xs, ys = rasterio.warp.transform(src, dst, xa.ravel(), ya.ravel())
    return np.asarray(xs).reshape(xa.shape), np.asarray(ys).reshape(xa.shape)


def _native_resolution_m(src, src_crs: CRS) -> float:
    """Geometric mean of the source pixel sizes, in metres."""
    rx, ry = abs(src.res[0]), abs(src.res[1])
    if src_crs.is_geographic:
        lat = 0.5 * (src.bounds.bottom + src.bounds.top)
        rx, ry = rx * _M_PER_DEG * math.cos(math.radians(lat)), ry * _M_PER_DEG
    else:
        unit = src_crs.linear_units_factor[1] if src_crs.linear_units_factor else 1.0
        rx, ry = rx * unit, ry * unit
    return float(math.sqrt(rx * ry))


def _read_window(src, src_crs: CRS, dst_crs: CRS, bounds_local) -> tuple[np.ndarray, object]:
    """Band 1 as float64 (nodata -> NaN) over the source window covering ``bounds_local``."""
    left, bottom, right, top = rasterio.warp.transform_bounds(dst_crs, src_crs, *bounds_local,
                                                              densify_pts=21)
    win = rasterio.windows.from_bounds(left, bottom, right, top, transform=src.transform)
    col, row = math.floor(win.col_off), math.floor(win.row_off)
    full = rasterio.windows.Window(0, 0, src.width, src.height)
    pad = rasterio.windows.Window(col - 2, row - 2, math.ceil(win.width) + 5,
                                  math.ceil(win.height) + 5)
    try:
        win = pad.intersection(full)
    except rasterio.errors.WindowError:  # the area of interest does not overlap the DEM
        return np.empty((0, 0)), src.transform
    band = src.read(1, window=win, masked=True)
    z = np.ma.filled(band.astype(np.float64), np.nan)
    return z, src.transform @ Affine.translation(win.col_off, win.row_off)
