"""Bilinear terrain sampling on a regular metric grid, callable from numba kernels.

The grid convention (shared with :class:`ppc_flight.terrain.dem.Terrain`): ``z[i, j]`` is the
elevation (m) at the cell centre

    east_j = x0 + j * dx,    north_i = y0 + i * dy,    dx > 0, dy > 0,

so row 0 is the SOUTH edge.  Inside a cell, with ``tx = (east - east_j) / dx`` and
``ty = (north - north_i) / dy`` in [0, 1],

    z(east, north) = (1-tx)(1-ty) z[i,j] + tx(1-ty) z[i,j+1] + (1-tx)ty z[i+1,j] + tx ty z[i+1,j+1]

and the gradient is the derivative of that bilinear patch.  Points outside the cell-centre hull
``[x0, x0 + (nx-1) dx] x [y0, y0 + (ny-1) dy]`` give NaN, as does any NaN (nodata) corner with a
non-zero weight.  Grids have at least 2 x 2 cells.

Along a straight segment the bilinear surface is a quadratic in the segment parameter inside each
cell; :func:`segment_max_and_mean` uses that to return the exact maximum and the exact mean of the
surface over a segment (split at grid lines, vertex of each quadratic, Simpson's rule per piece).

A grid may also carry one **offset per cell**, ``offset[i, j]`` ``(ny - 1, nx - 1)`` for the cell
between nodes ``(i, j)`` and ``(i + 1, j + 1)``: :func:`surface_elevation` is the bilinear surface
plus the offset of the cell the point lies in (the planner's conservative surface,
:func:`~ppc_flight.terrain.source.bounded_grid`).

Example
-------
>>> import numpy as np
>>> z = np.array([[0.0, 1.0], [2.0, 3.0]])
>>> float(bilinear_elevation(z, 0.0, 0.0, 10.0, 10.0, 5.0, 5.0))
1.5
"""

from __future__ import annotations

import math

import numpy as np

from ppc_flight.util.jit import kernel


@kernel
def _cell(z, x0, y0, dx, dy, east, north):
    """Cell indices ``(i, j)`` and fractions ``(tx, ty)``; ``i = -1`` when outside the grid."""
    ny, nx = z.shape
    fx = (east - x0) / dx
    fy = (north - y0) / dy
    if not (fx >= 0.0 and fy >= 0.0 and fx <= nx - 1 and fy <= ny - 1):  # also rejects NaN
        return -1, -1, 0.0, 0.0
    j = min(int(fx), nx - 2)
    i = min(int(fy), ny - 2)
    return i, j, fx - j, fy - i


@kernel
def _in_cell(z, i, j, tx, ty):
    """The bilinear patch of cell ``(i, j)`` at fractions ``(tx, ty)``; a zero-weight nodata corner
    does not poison it."""
    out = 0.0
    for di in range(2):
        wy = ty if di else 1.0 - ty
        for dj in range(2):
            w = wy * (tx if dj else 1.0 - tx)
            if w > 0.0:
                out += w * z[i + di, j + dj]
    return out


@kernel
def bilinear_elevation(z, x0, y0, dx, dy, east, north):
    """Bilinear elevation (m) at one point ``(east, north)`` (m); NaN outside or on nodata.

    ``z`` is the ``(ny, nx)`` float64 grid described in the module docstring.
    """
    i, j, tx, ty = _cell(z, x0, y0, dx, dy, east, north)
    if i < 0:
        return np.nan
    return _in_cell(z, i, j, tx, ty)


@kernel
def bilinear_gradient(z, x0, y0, dx, dy, east, north):
    """Gradient ``(dz/deast, dz/dnorth)`` (m/m) of the bilinear surface at one point; NaN outside."""
    i, j, tx, ty = _cell(z, x0, y0, dx, dy, east, north)
    if i < 0:
        return np.nan, np.nan
    gx = ((1.0 - ty) * (z[i, j + 1] - z[i, j]) + ty * (z[i + 1, j + 1] - z[i + 1, j])) / dx
    gy = ((1.0 - tx) * (z[i + 1, j] - z[i, j]) + tx * (z[i + 1, j + 1] - z[i, j + 1])) / dy
    return gx, gy


@kernel
def surface_elevation(z, offset, x0, y0, dx, dy, east, north):
    """The bilinear surface plus the offset of the cell ``(east, north)`` lies in (module
    docstring), m; NaN outside the grid, on nodata or where the offset is NaN."""
    i, j, tx, ty = _cell(z, x0, y0, dx, dy, east, north)
    if i < 0:
        return np.nan
    return _in_cell(z, i, j, tx, ty) + offset[i, j]


@kernel
def sample_surface(z, offset, x0, y0, dx, dy, east, north):
    """:func:`surface_elevation` at many points: 1-D ``(n,)`` inputs; returns ``(n,)``."""
    out = np.empty(east.shape[0])
    for k in range(east.shape[0]):
        out[k] = surface_elevation(z, offset, x0, y0, dx, dy, east[k], north[k])
    return out


@kernel
def sample_elevation(z, x0, y0, dx, dy, east, north):
    """Bilinear elevation at many points: ``east``, ``north`` are 1-D ``(n,)``; returns ``(n,)``."""
    out = np.empty(east.shape[0])
    for k in range(east.shape[0]):
        out[k] = bilinear_elevation(z, x0, y0, dx, dy, east[k], north[k])
    return out


@kernel
def sample_gradient(z, x0, y0, dx, dy, east, north):
    """Bilinear gradient at many points: 1-D ``(n,)`` inputs; returns ``(n, 2)`` (d/deast, d/dnorth)."""
    out = np.empty((east.shape[0], 2))
    for k in range(east.shape[0]):
        gx, gy = bilinear_gradient(z, x0, y0, dx, dy, east[k], north[k])
        out[k, 0] = gx
        out[k, 1] = gy
    return out


@kernel
def _crossings(a, b, origin, step, out, n):
    """Append to ``out[n:]`` the parameters t in (0, 1) where ``a + t (b - a)`` crosses a grid line."""
    if b == a:
        return n
    lo, hi = min(a, b), max(a, b)
    k = math.floor((lo - origin) / step) + 1
    while origin + k * step < hi:
        out[n] = (origin + k * step - a) / (b - a)
        n += 1
        k += 1
    return n


@kernel
def segment_max_and_mean(z, x0, y0, dx, dy, e0, n0, e1, n1):
    """Exact maximum and mean (over the segment parameter) of the bilinear surface on a segment.

    The segment runs from ``(e0, n0)`` to ``(e1, n1)`` (m); see :func:`segment_excess`.
    """
    return segment_excess(z, x0, y0, dx, dy, e0, n0, e1, n1, 0.0, 0.0)


@kernel
def segment_excess(z, x0, y0, dx, dy, e0, n0, e1, n1, h0, h1):
    """Exact max and mean over ``t in [0, 1]`` of ``z(p(t)) - (h0 + t (h1 - h0))``.

    ``p(t)`` runs from ``(e0, n0)`` to ``(e1, n1)`` (m); ``h`` is a height linear along the segment
    (e.g. a flight altitude).  The segment is split where it crosses grid lines; on each piece the
    surface minus the line is a quadratic in t, so the maximum is at a piece end or at the
    quadratic's vertex, and Simpson's rule integrates it exactly.  NaN if any part of the segment
    is outside the grid or touches nodata.
    """
    return _piecewise_excess(z, z, False, x0, y0, dx, dy, e0, n0, e1, n1, h0, h1)


@kernel
def surface_segment_excess(z, offset, x0, y0, dx, dy, e0, n0, e1, n1, h0, h1):
    """:func:`segment_excess` of the surface with the cells' ``offset`` (module docstring): each
    piece lies in one cell, whose offset it adds."""
    return _piecewise_excess(z, offset, True, x0, y0, dx, dy, e0, n0, e1, n1, h0, h1)


@kernel
def _piecewise_excess(z, offset, with_offset, x0, y0, dx, dy, e0, n0, e1, n1, h0, h1):
    """The loop of :func:`segment_excess` over the pieces between grid lines; ``with_offset``:
    each piece's values raised by its cell's ``offset``."""
    nmax = int(abs(e1 - e0) / dx + abs(n1 - n0) / dy) + 4
    ts = np.empty(nmax + 2)
    ts[0] = 0.0
    m = _crossings(e0, e1, x0, dx, ts, 1)
    m = _crossings(n0, n1, y0, dy, ts, m)
    ts[m] = 1.0
    m += 1
    ts = np.sort(ts[:m])
    zmax = -np.inf
    total = 0.0
    de = e1 - e0
    dn = n1 - n0
    dh = h1 - h0
    for p in range(m - 1):
        ta = ts[p]
        tb = ts[p + 1]
        h = tb - ta
        tm = 0.5 * (ta + tb)
        za = bilinear_elevation(z, x0, y0, dx, dy, e0 + ta * de, n0 + ta * dn) - (h0 + ta * dh)
        zb = bilinear_elevation(z, x0, y0, dx, dy, e0 + tb * de, n0 + tb * dn) - (h0 + tb * dh)
        zm = bilinear_elevation(z, x0, y0, dx, dy, e0 + tm * de, n0 + tm * dn) - (h0 + tm * dh)
        if with_offset:
            i, j, _, _ = _cell(z, x0, y0, dx, dy, e0 + tm * de, n0 + tm * dn)
            lift = offset[i, j] if i >= 0 else np.nan
            za += lift
            zb += lift
            zm += lift
        if math.isnan(za) or math.isnan(zb) or math.isnan(zm):
            return np.nan, np.nan
        total += h * (za + 4.0 * zm + zb) / 6.0
        zmax = max(zmax, za, zb)
        # quadratic through (0, za), (1/2, zm), (1, zb) in the local parameter u = (t - ta) / h
        curv = 4.0 * (za - 2.0 * zm + zb)          # second derivative in u
        if curv < 0.0 and h > 0.0:
            slope0 = 4.0 * zm - 3.0 * za - zb      # first derivative at u = 0
            u = -slope0 / curv
            if 0.0 < u < 1.0:
                zmax = max(zmax, za + slope0 * u + 0.5 * curv * u * u)
    return zmax, total
