r"""The source DEM as the truth: its own raster, bilinear in its own CRS, sampled at working points.

Reprojecting a DEM to the metric working grid of :class:`~ppc_flight.terrain.dem.Terrain` resamples
it, and bilinear resampling cuts peaks and ridge crests that fall between working cell centres (by
7-8 m on 3" ridges, DESIGN section 7).  :class:`SourceDem` keeps the source pixels of the area read
and evaluates the surface the DEM itself defines: bilinear between the source cell centres, in the
source CRS.  Points come in the working CRS (metres); they are mapped to the source CRS with PROJ
(``rasterio.warp.transform``, exact, not GDAL's approximate warper transformer) and then to
fractional pixel coordinates with the raster's affine transform,

    (col, row) = ~transform * (x, y) - (1/2, 1/2)          (cell centres at integers),

where the surface is the bilinear interpolant of the stored values ``z[row, col]`` (row 0 first as
stored, NaN = nodata): affine maps keep bilinear patches bilinear, so this is the DEM's own bilinear
surface for any north-up, bottom-up or rotated transform.  For terrain built in memory
(:meth:`Terrain.from_array <ppc_flight.terrain.dem.Terrain.from_array>`, synthetic DEMs) the
working grid is the source: :meth:`SourceDem.from_terrain` wraps it with an identity CRS map.

Maxima along a chord (:meth:`SourceDem.chord_max_m`): a chord straight in the working CRS maps to
a curve in pixel space that deviates from the straight pixel segment between its mapped end points
by at most ``delta`` (computed from the mapped midpoint; the map is smooth, so over one chord the
deviation is a quadratic bulge whose largest value is at the midpoint, and ``2 delta`` bounds it
with the cubic term).  The exact maximum of the bilinear surface on the straight pixel segment
(:func:`~ppc_flight.terrain.sampling.segment_max_and_mean`) plus ``2 delta G`` (``G`` the largest
difference between adjacent source values, a Lipschitz bound per pixel) is therefore an upper bound
of the source terrain on the chord; over 10 m chords ``delta`` is ~1e-9 pixel and the margin below
a micrometre.  In the identity case the margin is zero and the maximum is exact.

:func:`support_max_grid` builds a conservative working grid: each node the exact maximum of the
source surface over the node's bilinear support (the 2 x 2 working cells around it), so that the
working bilinear surface is >= the source everywhere.  It over-estimates the terrain by up to
slope x working cell, so it is an option, not the default (see :mod:`~ppc_flight.terrain.route`).

Example
-------
>>> import numpy as np
>>> from ppc_flight.terrain.dem import Terrain
>>> t = Terrain.from_array(np.array([[100.0, 110.0], [120.0, 130.0]]), dx_m=90.0)
>>> src = SourceDem.from_terrain(t)
>>> src.elevation_m(np.array([t.x0_m + 45.0]), np.array([t.y0_m + 45.0]))
array([115.])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import rasterio.warp
from rasterio.crs import CRS
from rasterio.transform import Affine

from ppc_flight.terrain.sampling import sample_elevation, segment_excess, segment_max_and_mean
from ppc_flight.util.jit import kernel


@dataclass(frozen=True, eq=False)
class SourceDem:
    """The source raster of a terrain: values ``z`` ``(rows, cols)`` float64 (m, NaN nodata) as
    stored (row 0 first), ``to_pixel`` the affine map from source CRS coordinates to fractional
    ``(col, row)`` with cell centres at integers, ``crs`` the source CRS and ``working_crs`` the CRS
    of the points the methods take (None: the same as ``crs``, no reprojection); ``cell_m`` the
    native cell size in metres (geometric mean of x and y)."""

    z: np.ndarray
    to_pixel: Affine
    crs: CRS
    working_crs: CRS | None = None
    path: str = "array"
    cell_m: float = 0.0
    lipschitz_m: float = field(default=0.0, repr=False)

    def __post_init__(self) -> None:
        z = np.ascontiguousarray(self.z, dtype=np.float64)
        z.setflags(write=False)
        object.__setattr__(self, "z", z)
        if self.lipschitz_m == 0.0 and z.size:
            steps = [np.abs(np.diff(z, axis=a)) for a in (0, 1)]
            g = max((float(np.nanmax(s)) if np.isfinite(s).any() else 0.0) for s in steps)
            object.__setattr__(self, "lipschitz_m", g)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_raster(cls, z: np.ndarray, transform: Affine, crs: CRS, working_crs: CRS,
                    path: str, cell_m: float) -> "SourceDem":
        """From a window ``z`` (rows as stored, NaN nodata) whose north-west corner is at
        ``transform`` (a rasterio window transform) in ``crs``."""
        to_pixel = Affine.translation(-0.5, -0.5) @ ~transform
        return cls(z, to_pixel, crs, None if working_crs == crs else working_crs, path, cell_m)

    @classmethod
    def from_terrain(cls, terrain) -> "SourceDem":
        """The working grid of a :class:`~ppc_flight.terrain.dem.Terrain` as its own source
        (terrain from an array: nothing was resampled)."""
        to_pixel = (Affine.scale(1.0 / terrain.dx_m, 1.0 / terrain.dy_m)
                    @ Affine.translation(-terrain.x0_m, -terrain.y0_m))
        return cls(terrain.elevation, to_pixel, terrain.crs, None, terrain.source,
                   math.sqrt(terrain.dx_m * terrain.dy_m))

    # ------------------------------------------------------------------ coordinates
    def pixel(self, east_m, north_m) -> tuple[np.ndarray, np.ndarray]:
        """Fractional ``(col, row)`` ``(n,)`` of working-CRS points ``(n,)`` (m)."""
        e = np.ascontiguousarray(east_m, dtype=np.float64).ravel()
        n = np.ascontiguousarray(north_m, dtype=np.float64).ravel()
        if self.working_crs is not None and e.size:
            x, y = rasterio.warp.transform(self.working_crs, self.crs, e, n)
            e, n = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        a = self.to_pixel
        return a.a * e + a.b * n + a.c, a.d * e + a.e * n + a.f

    # ------------------------------------------------------------------ sampling
    def elevation_m(self, east_m: np.ndarray, north_m: np.ndarray) -> np.ndarray:
        """Source elevation (m) ``(n,)`` at working-CRS points ``east_m, north_m`` ``(n,)`` (m):
        bilinear between the source cell centres, in the source CRS; NaN off the raster (outside
        its cell-centre hull) or on nodata."""
        col, row = self.pixel(east_m, north_m)
        return sample_elevation(self.z, 0.0, 0.0, 1.0, 1.0, col, row)

    def chord_max_m(self, east_m: np.ndarray, north_m: np.ndarray) -> np.ndarray:
        """Upper bound ``(n-1,)`` (m) of the source terrain on each chord of the track
        ``east_m, north_m`` ``(n,)`` (m), exact for an identity map (module docstring); NaN
        where a chord leaves the raster or touches nodata."""
        e = np.ascontiguousarray(east_m, dtype=np.float64)
        n = np.ascontiguousarray(north_m, dtype=np.float64)
        col, row = self.pixel(e, n)
        if self.working_crs is None:
            return _chord_max(self.z, col, row, col, row, 0.0)
        mc, mr = self.pixel(0.5 * (e[1:] + e[:-1]), 0.5 * (n[1:] + n[:-1]))
        return _chord_max(self.z, col, row, mc, mr, self.lipschitz_m)

    def chord_min_clearance_m(self, east_m, north_m, alt_m) -> np.ndarray:
        """Lower bound ``(n-1,)`` of ``alt - source terrain`` on each chord, ``alt_m`` ``(n,)``
        linear along it, by :meth:`chord_max_m` of the terrain relative to the chord's line."""
        col, row = self.pixel(east_m, north_m)
        mc, mr = (self.pixel(0.5 * (east_m[1:] + east_m[:-1]), 0.5 * (north_m[1:] + north_m[:-1]))
                  if self.working_crs is not None else (col, row))
        return _chord_min_clearance(self.z, col, row, mc, mr, np.ascontiguousarray(alt_m, float),
                                    self.lipschitz_m if self.working_crs is not None else 0.0)


@kernel
def _deviation(col, row, mc, mr, i):
    """Distance (pixels) of the mapped chord midpoint from the straight pixel segment's midpoint."""
    return math.hypot(mc[i] - 0.5 * (col[i] + col[i + 1]), mr[i] - 0.5 * (row[i] + row[i + 1]))


@kernel
def _chord_max(z, col, row, mc, mr, lipschitz):
    out = np.empty(col.shape[0] - 1)
    for i in range(col.shape[0] - 1):
        zmax = segment_max_and_mean(z, 0.0, 0.0, 1.0, 1.0, col[i], row[i], col[i + 1], row[i + 1])[0]
        out[i] = zmax + 2.0 * lipschitz * _deviation(col, row, mc, mr, i) if lipschitz > 0.0 else zmax
    return out


@kernel
def _chord_min_clearance(z, col, row, mc, mr, alt, lipschitz):
    out = np.empty(col.shape[0] - 1)
    for i in range(col.shape[0] - 1):
        ex = segment_excess(z, 0.0, 0.0, 1.0, 1.0, col[i], row[i], col[i + 1], row[i + 1],
                            alt[i], alt[i + 1])[0]
        if lipschitz > 0.0:
            ex += 2.0 * lipschitz * _deviation(col, row, mc, mr, i)
        out[i] = -ex
    return out


@kernel
def _lattice_edge_max(z, col, row):
    """Exact source maxima on the straight pixel segments of the lattice's unit edges:
    ``(horizontal (ny+2, nx+1), vertical (ny+1, nx+2))`` for a lattice ``(ny+2, nx+2)``."""
    ly, lx = col.shape
    hor = np.empty((ly, lx - 1))
    ver = np.empty((ly - 1, lx))
    for i in range(ly):
        for j in range(lx):
            if j + 1 < lx:
                hor[i, j] = segment_max_and_mean(z, 0.0, 0.0, 1.0, 1.0, col[i, j], row[i, j],
                                                 col[i, j + 1], row[i, j + 1])[0]
            if i + 1 < ly:
                ver[i, j] = segment_max_and_mean(z, 0.0, 0.0, 1.0, 1.0, col[i, j], row[i, j],
                                                 col[i + 1, j], row[i + 1, j])[0]
    return hor, ver


@kernel
def _bulge(col, row, ai, aj, mi, mj, bi, bj):
    """Distance (pixels) of lattice node ``m`` from the midpoint of the pixel segment ``a``-``b``."""
    return math.hypot(col[mi, mj] - 0.5 * (col[ai, aj] + col[bi, bj]),
                      row[mi, mj] - 0.5 * (row[ai, aj] + row[bi, bj]))


@kernel
def _support_max(z, col, row, lipschitz):
    """Each interior lattice node's max of the source bilinear surface over the quadrilateral of
    its 8 neighbours (pixel coordinates ``col, row`` ``(ny+2, nx+2)``), as ``(ny, nx)``.

    A bilinear patch has no strict interior maximum, so the maximum over a convex region is on its
    boundary: on the region's edges (exact segment maxima of the unit lattice edges, plus the
    bulge margin of the module docstring measured on the whole side, whose midpoint is a lattice
    node) or on source cell lines inside it, where the surface is linear between source nodes,
    hence at a source node inside the region.
    """
    ny, nx = col.shape[0] - 2, col.shape[1] - 2
    zr, zc = z.shape
    hor, ver = _lattice_edge_max(z, col, row)
    out = np.empty((ny, nx))
    for i in range(ny):
        for j in range(nx):
            # lattice node (i + 1, j + 1); sides: south row i, north row i + 2, west col j, east j + 2
            best = max(max(hor[i, j], hor[i, j + 1])
                       + 2.0 * lipschitz * _bulge(col, row, i, j, i, j + 1, i, j + 2),
                       max(hor[i + 2, j], hor[i + 2, j + 1])
                       + 2.0 * lipschitz * _bulge(col, row, i + 2, j, i + 2, j + 1, i + 2, j + 2),
                       max(ver[i, j], ver[i + 1, j])
                       + 2.0 * lipschitz * _bulge(col, row, i, j, i + 1, j, i + 2, j),
                       max(ver[i, j + 2], ver[i + 1, j + 2])
                       + 2.0 * lipschitz * _bulge(col, row, i, j + 2, i + 1, j + 2, i + 2, j + 2))
            sides = (hor[i, j], hor[i, j + 1], hor[i + 2, j], hor[i + 2, j + 1],
                     ver[i, j], ver[i + 1, j], ver[i, j + 2], ver[i + 1, j + 2])
            nan = False
            for v in sides:
                nan |= math.isnan(v)
            if nan:
                out[i, j] = np.nan
                continue
            cmin = min(col[i, j], col[i, j + 2], col[i + 2, j], col[i + 2, j + 2])
            cmax = max(col[i, j], col[i, j + 2], col[i + 2, j], col[i + 2, j + 2])
            rmin = min(row[i, j], row[i, j + 2], row[i + 2, j], row[i + 2, j + 2])
            rmax = max(row[i, j], row[i, j + 2], row[i + 2, j], row[i + 2, j + 2])
            for r in range(max(0, int(math.ceil(rmin))), min(zr - 1, int(math.floor(rmax))) + 1):
                for c in range(max(0, int(math.ceil(cmin))), min(zc - 1, int(math.floor(cmax))) + 1):
                    if _inside_quad(col, row, i + 1, j + 1, c, r):
                        v = z[r, c]
                        if math.isnan(v):
                            nan = True
                        elif v > best:
                            best = v
            out[i, j] = np.nan if nan else best
    return out


@kernel
def _inside_quad(col, row, i, j, c, r):
    """Whether pixel point ``(c, r)`` is inside (or on) the quadrilateral of lattice nodes
    ``(i +- 1, j +- 1)`` (convex, either orientation)."""
    ci = (-1, -1, 1, 1)
    cj = (-1, 1, 1, -1)
    pos, neg = False, False
    for k in range(4):
        a_c, a_r = col[i + ci[k], j + cj[k]], row[i + ci[k], j + cj[k]]
        b_c, b_r = col[i + ci[(k + 1) % 4], j + cj[(k + 1) % 4]], row[i + ci[(k + 1) % 4], j + cj[(k + 1) % 4]]
        cross = (b_c - a_c) * (r - a_r) - (b_r - a_r) * (c - a_c)
        pos |= cross > 1e-12
        neg |= cross < -1e-12
    return not (pos and neg)


def support_max_grid(source: SourceDem, x0_m: float, y0_m: float, dx_m: float, dy_m: float,
                     shape: tuple[int, int]) -> np.ndarray:
    """Conservative working grid ``shape = (ny, nx)`` (row 0 south, the convention of
    :mod:`~ppc_flight.terrain.sampling`): node ``(i, j)`` at ``(x0 + j dx, y0 + i dy)`` holds the
    maximum of the source surface over the 2 x 2 working cells around it (plus the bulge margin),
    so the working bilinear surface bounds the source from above everywhere; NaN where that
    region leaves the raster or touches nodata."""
    ny, nx = shape
    ee, nn = np.meshgrid(x0_m + dx_m * np.arange(-1, nx + 1), y0_m + dy_m * np.arange(-1, ny + 1))
    col, row = source.pixel(ee, nn)
    lip = source.lipschitz_m if source.working_crs is not None else 0.0
    return _support_max(source.z, col.reshape(ee.shape), row.reshape(ee.shape), lip)
