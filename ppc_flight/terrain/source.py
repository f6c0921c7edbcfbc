r"""The source DEM as the truth: its own raster, bilinear in its own CRS, sampled at working points.

Reprojecting a DEM to the metric working grid of :class:`~ppc_flight.terrain.dem.Terrain` resamples
it, and bilinear resampling cuts peaks and ridge crests that fall between working cell centres (by
7-8 m on 3" ridges).  :class:`SourceDem` keeps the source pixels of the area read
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
slope x working cell (a cliff of slope 2 under a 28 m grid: over 100 m).

:func:`bounded_grid` builds the planner's conservative surface with a bounded bias instead: the
nodes are the source itself at the working nodes, ``W`` the bilinear surface through them, and
every working cell gets one offset, ``offset = max_cell (S - W) + margin``, so that ``W + offset
>= S`` in the cell (:func:`~ppc_flight.terrain.sampling.surface_elevation`).  ``S - W`` is the
interpolation error of the source, not its slope: it vanishes on a plane and is small on smooth
slopes, whatever their steepness.  The maximum is taken over a ``k x k`` lattice of sub-squares of
the cell (``k = SUBCELLS``) with the margin of what a sub-square can hide: ``W`` is bilinear in the
sub-square, so ``S - W`` exceeds the bilinear interpolant of its corner values by at most what
``S`` does, ``<= L h / sqrt(2)`` for ``S`` of slope at most ``L`` (m/m, over the source pixels the
cell touches) and the sub-square's diagonal ``h``; plus the map's bulge ``2 delta G`` (above).  The
bias of the surface over the source in a cell is at most ``max - min`` of the sampled ``S - W``
plus twice the margin, returned beside the offsets.

:meth:`SourceDem.lattice` makes a fast sampler of the same surface for per-step use (the plant's
ground, 120 times a simulated second): the working-to-pixel map is sampled exactly on a lattice of
:data:`LATTICE_M` spacing and interpolated bilinearly between its nodes (the map's curvature over
a kilometre moves a point by about a centimetre; tested against the exact map), then the source is
sampled in pixel space (:func:`lattice_elevation`), about a microsecond a point instead of the
exact map's few hundred.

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
from typing import NamedTuple

import numpy as np
import rasterio.warp
from rasterio.crs import CRS
from rasterio.transform import Affine

from ppc_flight.terrain.sampling import (bilinear_elevation, sample_elevation, segment_excess,
                                         segment_max_and_mean)
from ppc_flight.util.jit import kernel


#: spacing (m) of the exactly mapped lattice of :meth:`SourceDem.lattice`
LATTICE_M = 500.0


class SourceLattice(NamedTuple):
    """:meth:`SourceDem.lattice`: the source values ``z``, the exact pixel coordinates ``col``,
    ``row`` ``(ny, nx)`` of the lattice nodes at ``(x0_m + j step_m, y0_m + i step_m)``."""

    z: np.ndarray
    col: np.ndarray
    row: np.ndarray
    x0_m: float
    y0_m: float
    step_m: float

    def elevation_m(self, east_m: float, north_m: float) -> float:
        """The source surface at one working-CRS point (m); NaN off the lattice or the raster."""
        return lattice_elevation(self.z, self.col, self.row, self.x0_m, self.y0_m, self.step_m,
                                 east_m, north_m)


@kernel
def lattice_elevation(z, col, row, x0, y0, step, east, north):
    """The source surface (m) at ``(east, north)`` through the lattice of :class:`SourceLattice`:
    the pixel coordinates interpolated bilinearly between lattice nodes, the source bilinear in
    pixel space; NaN off the lattice, off the raster or on nodata."""
    c = bilinear_elevation(col, x0, y0, step, step, east, north)
    r = bilinear_elevation(row, x0, y0, step, step, east, north)
    if math.isnan(c) or math.isnan(r):
        return np.nan
    return bilinear_elevation(z, 0.0, 0.0, 1.0, 1.0, c, r)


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

    def lattice(self, east_lo_m: float, north_lo_m: float, east_hi_m: float, north_hi_m: float,
                spacing_m: float | None = None) -> "SourceLattice":
        """The fast sampler of this surface over the working-CRS box (m): the map to pixel
        coordinates sampled exactly every ``spacing_m`` (default :data:`LATTICE_M`; module
        docstring)."""
        step = float(spacing_m or LATTICE_M)
        nx = max(2, int(math.ceil((east_hi_m - east_lo_m) / step)) + 1)
        ny = max(2, int(math.ceil((north_hi_m - north_lo_m) / step)) + 1)
        ee, nn = np.meshgrid(east_lo_m + step * np.arange(nx), north_lo_m + step * np.arange(ny))
        col, row = self.pixel(ee, nn)
        return SourceLattice(self.z, col.reshape(ee.shape), row.reshape(ee.shape),
                             float(east_lo_m), float(north_lo_m), step)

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


#: sub-squares per side of a working cell in :func:`bounded_grid`
SUBCELLS = 8


@kernel
def _pixel_slopes(z):
    """``(gc, gr)`` ``(rows - 1, cols - 1)``: per source pixel (the patch between source nodes
    ``(r, c)`` and ``(r + 1, c + 1)``) the largest ``|dS/dcol|`` and ``|dS/drow|`` of its bilinear
    patch (m per pixel), NaN where a corner is nodata."""
    rows, cols = z.shape
    gc = np.empty((rows - 1, cols - 1))
    gr = np.empty((rows - 1, cols - 1))
    for r in range(rows - 1):
        for c in range(cols - 1):
            gc[r, c] = max(abs(z[r, c + 1] - z[r, c]), abs(z[r + 1, c + 1] - z[r + 1, c]))
            gr[r, c] = max(abs(z[r + 1, c] - z[r, c]), abs(z[r + 1, c + 1] - z[r, c + 1]))
    return gc, gr


@kernel
def _cell_offsets(z, col, row, mid_col, mid_row, nodes, dx, dy, k, gc, gr):
    """Offsets and bias bounds ``(ny - 1, nx - 1)`` of the working cells (module docstring):
    node pixel coordinates ``col, row`` ``(ny, nx)``, the cells' exact centre pixel coordinates
    ``mid_col, mid_row`` ``(ny - 1, nx - 1)``, the node values ``nodes`` ``(ny, nx)`` (the source
    at the nodes), the cell size ``dx, dy`` (m), ``k`` sub-squares per side, the pixel slopes
    ``gc, gr`` of :func:`_pixel_slopes`."""
    ny, nx = nodes.shape
    rows, cols = z.shape
    offset = np.empty((ny - 1, nx - 1))
    bias = np.empty((ny - 1, nx - 1))
    half_diag = 0.5 * math.sqrt(dx * dx + dy * dy) / k
    for i in range(ny - 1):
        for j in range(nx - 1):
            c00, r00 = col[i, j], row[i, j]
            c01, r01 = col[i, j + 1], row[i, j + 1]
            c10, r10 = col[i + 1, j], row[i + 1, j]
            c11, r11 = col[i + 1, j + 1], row[i + 1, j + 1]
            w00, w01, w10, w11 = nodes[i, j], nodes[i, j + 1], nodes[i + 1, j], nodes[i + 1, j + 1]
            hi, lo, bad = -np.inf, np.inf, False
            for a in range(k + 1):
                tx = a / k
                for b in range(k + 1):
                    ty = b / k
                    p = (1.0 - tx) * (1.0 - ty)
                    q = tx * (1.0 - ty)
                    s = (1.0 - tx) * ty
                    t = tx * ty
                    c = p * c00 + q * c01 + s * c10 + t * c11
                    r = p * r00 + q * r01 + s * r10 + t * r11
                    d = bilinear_elevation(z, 0.0, 0.0, 1.0, 1.0, c, r) - (
                        p * w00 + q * w01 + s * w10 + t * w11)
                    if math.isnan(d):
                        bad = True
                    else:
                        hi = max(hi, d)
                        lo = min(lo, d)
            if bad:
                offset[i, j] = np.nan
                bias[i, j] = np.nan
                continue
            # the source's slope (m/m) over the pixels the cell touches: pixel gradients mapped
            # through the cell's metres-per-pixel (its corner differences)
            cmin = max(int(math.floor(min(c00, c01, c10, c11))), 0)
            cmax = min(int(math.ceil(max(c00, c01, c10, c11))), cols - 1)
            rmin = max(int(math.floor(min(r00, r01, r10, r11))), 0)
            rmax = min(int(math.ceil(max(r00, r01, r10, r11))), rows - 1)
            g_c, g_r = 0.0, 0.0
            for rr in range(rmin, max(rmax, rmin + 1)):
                for cc in range(cmin, max(cmax, cmin + 1)):
                    if rr < rows - 1 and cc < cols - 1:
                        g_c = max(g_c, gc[rr, cc])
                        g_r = max(g_r, gr[rr, cc])
            de_c, de_r = abs(c01 - c00), abs(r01 - r00)          # pixels per cell east
            dn_c, dn_r = abs(c10 - c00), abs(r10 - r00)          # pixels per cell north
            slope_e = (g_c * de_c + g_r * de_r) / dx
            slope_n = (g_c * dn_c + g_r * dn_r) / dy
            slope = math.sqrt(slope_e * slope_e + slope_n * slope_n)
            # the map's bulge at the cell centre, in pixels
            delta = math.hypot(mid_col[i, j] - 0.25 * (c00 + c01 + c10 + c11),
                               mid_row[i, j] - 0.25 * (r00 + r01 + r10 + r11))
            margin = slope * half_diag + 2.0 * delta * max(g_c, g_r)
            offset[i, j] = hi + margin
            bias[i, j] = hi - lo + 2.0 * margin     # the minimum of S - W may hide a margin too
    return offset, bias


def bounded_grid(source: SourceDem, x0_m: float, y0_m: float, dx_m: float, dy_m: float,
                 shape: tuple[int, int], subcells: int = SUBCELLS
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The planner's conservative surface (module docstring) on the working grid ``shape = (ny,
    nx)`` (row 0 south; node ``(i, j)`` at ``(x0 + j dx, y0 + i dy)``): ``(nodes (ny, nx), offsets
    (ny - 1, nx - 1), bias (ny - 1, nx - 1))`` -- the source at the nodes, each cell's offset and
    the bound of the surface's bias over the source in each cell (m; NaN where a cell leaves the
    raster or touches nodata)."""
    ny, nx = shape
    ee, nn = np.meshgrid(x0_m + dx_m * np.arange(nx), y0_m + dy_m * np.arange(ny))
    col, row = source.pixel(ee, nn)
    col, row = col.reshape(ee.shape), row.reshape(ee.shape)
    nodes = sample_elevation(source.z, 0.0, 0.0, 1.0, 1.0, col.ravel(), row.ravel()).reshape(
        ee.shape)
    me, mn = ee[:-1, :-1] + 0.5 * dx_m, nn[:-1, :-1] + 0.5 * dy_m
    mid_col, mid_row = source.pixel(me, mn)
    gc, gr = _pixel_slopes(source.z)
    offsets, bias = _cell_offsets(source.z, col, row, mid_col.reshape(me.shape),
                                  mid_row.reshape(me.shape), nodes, float(dx_m), float(dy_m),
                                  int(subcells), gc, gr)
    return nodes, offsets, bias
