r"""Vertical profile: the lowest altitude with ground clearance, climb/dive-angle and load-factor limits.

Along a ground track of nodes ``0..n-1`` (chord lengths ``ds_i``, distance ``s_i``), the altitude is
linear between nodes.  Clearance must hold on the whole track, not only at the nodes: with
``zmax_i`` an upper bound of the terrain over chord i (exact for the bilinear working grid,
:func:`~ppc_flight.terrain.sampling.segment_max_and_mean`, or the source raster's,
:meth:`~ppc_flight.terrain.source.SourceDem.chord_max_m`), the node lower bound

    lo_i = clearance + max(zmax_{i-1}, zmax_i)

makes ``alt >= terrain + clearance`` hold everywhere on both adjacent chords.

**Angle limits only** (:func:`envelope_profile`).  The problem

    minimise sum_i a_i   s.t.  a_i >= lo_i,
                               a_{i+1} - a_i <= tan(climb) ds_i,   a_i - a_{i+1} <= tan(dive) ds_i

is a system of difference constraints whose feasible set is closed under the pointwise minimum, so
it has a least element, ``a_i = max_k (lo_k - dist(k, i))``, which minimises every a_i at once.  A
forward pass ``f_i = max(lo_i, f_{i-1} - tan(dive) ds_{i-1})`` and a backward pass
``a_i = max(f_i, a_{i+1} - tan(climb) ds_i)`` compute it exactly in O(n).  Its slope kinks at
crests are what an aircraft cannot fly (-4.5 / +6 g at 600 km/h).

**Load-factor limits** (:func:`load_limited_profile`).  With chord slopes ``m_i = (a_{i+1} - a_i)
/ ds_i`` and ``h_i = (ds_{i-1} + ds_i) / 2`` the distance between the midpoints of the chords
meeting at node i, the flown profile is the C1 curve that rounds each node with the parabola
tangent to both chords at their midpoints; its second derivative over ground distance is constant
around node i,

    a''_i = (m_i - m_{i-1}) / h_i            (1/m; 0 at the two end nodes).

At constant ground speed V the vertical acceleration is ``V^2 a''`` and the load factor normal to
the flight path (what the pilot feels, 1 in level flight) is exactly

    n = cos(gamma) (1 + V^2 a'' / g),        gamma = atan(a')  the flight-path angle.

The limits bound the vertical acceleration, ``max_push_g <= V^2 a'' / g <= max_pull_g``: linear
constraints ``-push_kappa h_i <= m_i - m_{i-1} <= pull_kappa h_i`` with ``kappa = dn g / V^2``
(600 km/h: 3 g is a radius of 944 m, -1.5 g of 1888 m).  Since ``cos(gamma) <= 1`` this gives
``n - 1 <= max_pull_g`` everywhere on the curve, and ``n - 1 >= max_push_g`` when
``max_push_g <= -1``; for a milder push-over (``-1 < max_push_g < 0``) the push bound is tightened
to ``(1 + max_push_g) / cos(gamma_max) - 1`` (``gamma_max`` the larger angle limit), which gives
``n - 1 >= max_push_g`` for every ``|gamma| <= gamma_max`` (:func:`push_bound_g`).  The recorded
commanded load factor at node i is ``n_i = cos(gamma_i) (1 + V^2 a''_i / g)`` with ``gamma_i`` the
curve's angle at the node (:func:`load_factor_g`).

Minimising the distance-weighted altitude ``sum_i w_i a_i`` (``w`` the trapezoid weights, so the
mean altitude over the track) under these constraints is a linear programme: n variables, 4n
sparse rows, solved with HiGHS (``scipy.optimize.linprog``) in about 0.1 s for the 34 km
Jacksboro route (3476 nodes).  It is always feasible (a constant altitude ``max lo`` is) and its
solution lies pointwise above the angle-only envelope, the least element of a larger set.  The
solver's tolerances are absorbed exactly: the constraints are solved with margins of
:data:`SLOPE_MARGIN` and :data:`CURVATURE_MARGIN` and the result is lifted onto ``lo``.

The reference is the piecewise-linear profile through the nodes, whose clearance is exact; the
rounded curve whose load factor is bounded lies within ``kappa ds^2 / 8`` of it (7 mm for 10 m
nodes at -1.5 g, 600 km/h), below it at crests.  The node bounds are sufficient, not necessary,
for clearance on the chords: compared with the continuous optimum the profile may sit higher by at
most the terrain's rise within one chord (``node_step_m`` x slope), and exactly at the clearance
over flat ground.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sparse
from scipy.optimize import linprog

from ppc_flight.errors import PPCInputError

from ppc_flight.terrain.sampling import segment_max_and_mean, surface_segment_excess
from ppc_flight.util.jit import kernel


@kernel
def chord_max_terrain(z, x0, y0, dx, dy, east, north):
    """Exact maximum of the bilinear terrain over each chord: ``(n-1,)`` for ``(n,)`` nodes (m)."""
    out = np.empty(east.shape[0] - 1)
    for i in range(east.shape[0] - 1):
        out[i] = segment_max_and_mean(z, x0, y0, dx, dy, east[i], north[i],
                                      east[i + 1], north[i + 1])[0]
    return out


@kernel
def chord_min_clearance(z, offset, x0, y0, dx, dy, east, north, alt):
    """Exact minimum of ``alt - surface`` over each chord, alt linear along it: ``(n-1,)`` (m);
    the surface of a grid with per-cell offsets (``Terrain.surface_args()``)."""
    out = np.empty(east.shape[0] - 1)
    for i in range(east.shape[0] - 1):
        out[i] = -surface_segment_excess(z, offset, x0, y0, dx, dy, east[i], north[i],
                                         east[i + 1], north[i + 1], alt[i], alt[i + 1])[0]
    return out


@kernel
def envelope_profile(lower_m, ds_m, tan_climb, tan_dive):
    """Least altitudes ``(n,)`` with ``a >= lower_m`` and the climb/dive limits (module docstring)."""
    n = lower_m.shape[0]
    a = lower_m.copy()
    for i in range(1, n):
        a[i] = max(a[i], a[i - 1] - tan_dive * ds_m[i - 1])
    for i in range(n - 2, -1, -1):
        a[i] = max(a[i], a[i + 1] - tan_climb * ds_m[i])
    return a


def clearance_bounds(chord_max_m: np.ndarray, clearance_m: float) -> np.ndarray:
    """Node lower bounds ``(n,)`` from the chord maxima ``(n-1,)``: clearance + max of both chords."""
    left = np.concatenate([chord_max_m[:1], chord_max_m])
    right = np.concatenate([chord_max_m, chord_max_m[-1:]])
    return clearance_m + np.maximum(left, right)


#: standard gravity (m/s^2): load factors in g
G_MPS2 = 9.80665

#: slope rows are solved this much tighter (m/m) than asked, so the solver's tolerance never shows
SLOPE_MARGIN = 1e-7

#: curvature rows are solved this much tighter (relative), for the same reason
CURVATURE_MARGIN = 1e-4


def push_bound_g(max_push_g: float, max_angle_deg: float) -> float:
    """The lower bound of ``V^2 a'' / g`` that keeps ``n - 1 >= max_push_g`` at every flight-path
    angle up to ``max_angle_deg`` (module docstring); < 0 unless the push limit is unattainable."""
    if max_push_g <= -1.0:
        return max_push_g
    return (1.0 + max_push_g) / math.cos(math.radians(max_angle_deg)) - 1.0


def load_limited_profile(lower_m: np.ndarray, ds_m: np.ndarray, tan_climb: float, tan_dive: float,
                         pull_kappa: float, push_kappa: float) -> np.ndarray:
    """Least mean altitude ``(n,)`` (m) with ``a >= lower_m`` ``(n,)``, the climb/dive slopes and
    ``-push_kappa <= a''_i <= pull_kappa`` (1/m, both > 0) at the interior nodes; ``ds_m``
    ``(n-1,)`` the chord lengths (m).  The LP of the module docstring (HiGHS)."""
    lower = np.ascontiguousarray(lower_m, dtype=np.float64)
    ds = np.ascontiguousarray(ds_m, dtype=np.float64)
    n = lower.size
    if n < 3:
        return envelope_profile(lower, ds, tan_climb, tan_dive)
    k = np.arange(n - 1)
    diff = sparse.csr_matrix((np.r_[-np.ones(n - 1), np.ones(n - 1)], (np.r_[k, k], np.r_[k, k + 1])),
                             shape=(n - 1, n))
    slopes = sparse.diags(1.0 / ds) @ diff
    bend = (slopes[1:] - slopes[:-1]).tocsr()                 # m_i - m_{i-1}, i = 1..n-2
    h = 0.5 * (ds[1:] + ds[:-1])
    rows = sparse.vstack([diff, -diff, bend, -bend]).tocsr()
    shrink = 1.0 - CURVATURE_MARGIN
    rhs = np.r_[(tan_climb - SLOPE_MARGIN) * ds, (tan_dive - SLOPE_MARGIN) * ds,
                shrink * pull_kappa * h, shrink * push_kappa * h]
    weights = np.r_[0.5 * ds[0], h, 0.5 * ds[-1]]
    # solve relative to min(lower): altitudes of order 1e3 m would cost digits in the tolerances
    base = float(lower.min())
    res = linprog(weights, A_ub=rows, b_ub=rhs, method="highs",
                  bounds=np.column_stack([lower - base, np.full(n, np.inf)]))
    if res.status != 0:
        raise PPCInputError(f"the vertical-profile LP failed ({res.message}); this is a bug")
    return np.maximum(res.x + base, lower)


def second_derivative(alt_m: np.ndarray, s_m: np.ndarray) -> np.ndarray:
    """``a''`` ``(n,)`` (1/m) of the rounded profile at the nodes (module docstring), 0 at the ends."""
    ds = np.diff(s_m)
    m = np.diff(alt_m) / ds
    out = np.zeros(alt_m.shape[0])
    out[1:-1] = np.diff(m) / (0.5 * (ds[1:] + ds[:-1]))
    return out


def load_factor_g(alt_m: np.ndarray, s_m: np.ndarray, speed_mps: float) -> np.ndarray:
    """Commanded normal load factor ``n`` ``(n,)`` (g) at the nodes of the profile ``alt_m``
    ``(n,)`` over distance ``s_m`` ``(n,)`` at ground speed ``speed_mps``:
    ``cos(gamma) (1 + V^2 a'' / g)``, ``gamma`` the rounded curve's angle at the node."""
    ds = np.diff(s_m)
    m = np.diff(alt_m) / ds
    # slope of the rounding parabola at node i: linear from m_{i-1} (chord midpoint) to m_i
    slope = np.r_[m[0], m[:-1] + (m[1:] - m[:-1]) * ds[:-1] / (ds[:-1] + ds[1:]), m[-1]]
    return np.cos(np.arctan(slope)) * (1.0 + speed_mps ** 2 * second_derivative(alt_m, s_m) / G_MPS2)
