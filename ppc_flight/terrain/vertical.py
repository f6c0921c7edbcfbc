r"""Vertical profile: the lowest altitude with ground clearance and climb/dive-angle limits.

Along a ground track of nodes ``0..n-1`` (chord lengths ``ds_i``), the altitude is linear between
nodes.  Clearance must hold on the whole track, not only at the nodes: with ``zmax_i`` the exact
maximum of the bilinear terrain over chord i (:func:`~ppc_flight.terrain.sampling.segment_max_and_mean`),
the node lower bound

    lo_i = clearance + max(zmax_{i-1}, zmax_i)

makes ``alt >= terrain + clearance`` hold everywhere on both adjacent chords.  The problem

    minimise sum_i a_i   s.t.  a_i >= lo_i,
                               a_{i+1} - a_i <= tan(climb) ds_i,   a_i - a_{i+1} <= tan(dive) ds_i

is a system of difference constraints whose feasible set is closed under the pointwise minimum, so
it has a least element, ``a_i = max_k (lo_k - dist(k, i))``, which minimises every a_i at once.  A
forward pass ``f_i = max(lo_i, f_{i-1} - tan(dive) ds_{i-1})`` and a backward pass
``a_i = max(f_i, a_{i+1} - tan(climb) ds_i)`` compute it exactly in O(n).  The node bounds are
sufficient, not necessary, for clearance on the chords: compared with the continuous optimum the
profile may sit higher by at most the terrain's rise within one chord (``node_step_m`` x slope),
and exactly at the clearance over flat ground.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ppc_flight.terrain.sampling import segment_excess, segment_max_and_mean


@njit(cache=True)
def chord_max_terrain(z, x0, y0, dx, dy, east, north):
    """Exact maximum of the bilinear terrain over each chord: ``(n-1,)`` for ``(n,)`` nodes (m)."""
    out = np.empty(east.shape[0] - 1)
    for i in range(east.shape[0] - 1):
        out[i] = segment_max_and_mean(z, x0, y0, dx, dy, east[i], north[i],
                                      east[i + 1], north[i + 1])[0]
    return out


@njit(cache=True)
def chord_min_clearance(z, x0, y0, dx, dy, east, north, alt):
    """Exact minimum of ``alt - terrain`` over each chord, alt linear along it: ``(n-1,)`` (m)."""
    out = np.empty(east.shape[0] - 1)
    for i in range(east.shape[0] - 1):
        out[i] = -segment_excess(z, x0, y0, dx, dy, east[i], north[i], east[i + 1], north[i + 1],
                                 alt[i], alt[i + 1])[0]
    return out


@njit(cache=True)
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
