"""The terrain-following horizon reward of one control instant (paper Section 5.2.1; the terms and
their scales: :mod:`ppc_flight.terrain_following.config`).

Every term is a non-negative cost in the log domain: :func:`state_penalty` (load factor, bank,
pitch, angle of attack, sideslip hinges) depends on the aircraft's state only, so on the structure
path it is shared by every replicate of a batch; :func:`position_penalty` (reference deviation at
the same time, below-reference, ground clearance against the DEM) depends on each replicate's
position, which :func:`position_costs` offsets from the nominal rollout instant by instant.  The
reference is held at its last point beyond its end.
"""

from __future__ import annotations

import math

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.terrain.sampling import surface_elevation
from ppc_flight.terrain_following.state import M_PER_FT, T_S
from ppc_flight.util.jit import kernel


@kernel
def _hinge(excess, scale):
    return (excess / scale) ** 2 if excess > 0.0 else 0.0


@kernel
def state_penalty(s, nz, rw):
    """Load-factor and attitude hinges of one instant: ``s`` (NX_SL,) state, ``nz`` (g),
    ``rw`` the :class:`RewardParams`."""
    c = _hinge(nz - rw.nz_max, rw.nz_scale) + _hinge(rw.nz_min - nz, rw.nz_scale)
    sc = rw.attitude_scale_rad
    c += _hinge(abs(s[sl.PHI]) - rw.max_bank_rad, sc) + _hinge(abs(s[sl.THETA]) - rw.max_pitch_rad, sc)
    c += _hinge(s[sl.ALPHA] - rw.alpha_max_rad, sc) + _hinge(rw.alpha_min_rad - s[sl.ALPHA], sc)
    c += _hinge(abs(s[sl.BETA]) - rw.max_sideslip_rad, sc)
    return c


@kernel
def shared_penalty(states, nz, rw, penalty, start):
    """The structure path's shared term: :func:`state_penalty` of instants ``start .. N - 1``
    into ``penalty`` (N,) (the earlier ones are already there) and the sum over all N, in order."""
    shared = 0.0
    for i in range(states.shape[0]):
        if i >= start:
            penalty[i] = state_penalty(states[i], nz[i], rw)
        shared += penalty[i]
    return shared


@kernel
def _lerp(a, k, w):
    return a[k] + w * (a[k + 1] - a[k])


@kernel(inline="always")
def reference_point(ref, t):
    """The reference ``ref`` (a :class:`Reference`) at ``t`` s since its start: ``(east, north,
    alt)`` m, linear between its samples and held at its ends."""
    nref = ref.east_m.shape[0]
    f = t / ref.dt_s
    k = int(math.floor(f))
    if k >= nref - 1:
        k, w = nref - 2, 1.0
    elif k < 0:
        k, w = 0, 0.0
    else:
        w = f - k
    return _lerp(ref.east_m, k, w), _lerp(ref.north_m, k, w), _lerp(ref.alt_m, k, w)


@kernel(inline="always")
def grid_point(pn, pe, h, params):
    """A point of the frame (``pn, pe, h`` ft) in the terrain grid: ``(east, north, alt)`` m."""
    return (pe * M_PER_FT + params.origin_east_m, pn * M_PER_FT + params.origin_north_m,
            h * M_PER_FT)


@kernel(inline="always")
def position_penalty(pn, pe, h, t, params):
    """Reference deviation, below-reference and ground-clearance terms of one point
    (``pn, pe, h`` ft in the frame, ``t`` s since the reference start; ``params`` a
    :class:`TFParams`).  Inlined into the kernels (numba IR): a call per point that passes the
    whole ``params`` by value cost ~8 % of a SAME iteration."""
    rw, dem = params.reward, params.terrain
    e, n, alt = grid_point(pn, pe, h, params)
    re, rn, ra = reference_point(params.reference, t)
    dv = alt - ra
    c = ((e - re) ** 2 + (n - rn) ** 2) / rw.horizontal_scale_m ** 2 + (dv / rw.vertical_scale_m) ** 2
    c += _hinge(-dv - rw.below_ref_limit_m, rw.below_ref_scale_m)
    ground = surface_elevation(dem.z_m, dem.offset_m, dem.x0_m, dem.y0_m, dem.dx_m, dem.dy_m, e, n)
    if ground != ground:
        return c + rw.off_dem_penalty
    return c + _hinge(rw.min_clearance_m - (alt - ground), rw.clearance_scale_m)


@kernel
def replicate_offsets(x0, xn):
    """``(B, 3)``: each replicate's navigation states ``x0[:, NAV]`` relative to the nominal
    rollout's start ``xn`` (pn, pe, h - h_atm), the running offsets of :func:`position_costs`."""
    offset = np.empty((x0.shape[0], 3))
    for b in range(x0.shape[0]):
        offset[b, 0] = x0[b, sl.PN]
        offset[b, 1] = x0[b, sl.PE]
        offset[b, 2] = x0[b, sl.H] - xn[sl.H]
    return offset


@kernel
def position_costs(x0, v, states, params, start, stop, offset, costs):
    """:func:`position_penalty` of every replicate ``b`` at instants ``start .. stop - 1`` into
    ``costs[b, i]`` (B, N): replicate ``b`` is at the nominal ``states[i]`` plus ``offset[b]``
    (B, 3), to which its disturbances ``v[b, i]`` are added instant by instant (updated)."""
    dtc = params.rollout.dt_s * params.rollout.steps
    for i in range(start, stop):
        for b in range(x0.shape[0]):
            offset[b, 0] += v[b, i, 0]
            offset[b, 1] += v[b, i, 1]
            offset[b, 2] += v[b, i, 2]
            costs[b, i] = position_penalty(states[i, sl.PN] + offset[b, 0],
                                           states[i, sl.PE] + offset[b, 1],
                                           states[i, sl.H] + offset[b, 2],
                                           x0[b, T_S] + dtc * (i + 1), params)


@kernel
def replicate_log_rewards(shared, costs, count, out):
    """``out[b] = -(shared + costs[b, 0] + ... + costs[b, count - 1])``, summed in that order."""
    for b in range(costs.shape[0]):
        c = shared
        for i in range(count):
            c += costs[b, i]
        out[b] = -c


#: the residuals of one instant (:func:`instant_residuals`), in this order
RESIDUAL_NAMES = ("nz_over", "nz_under", "bank", "pitch", "alpha_over", "alpha_under",
                  "sideslip", "east", "north", "vertical", "below_reference", "clearance")
N_RESIDUALS = len(RESIDUAL_NAMES)


@kernel
def _excess(excess, scale):
    return excess / scale if excess > 0.0 else 0.0


@kernel
def instant_residuals(s, nz, t, params, r):
    """The per-instant reward as residuals ``r`` (N_RESIDUALS,) (RESIDUAL_NAMES), for
    Gauss-Newton methods: ``sum(r**2)`` is :func:`state_penalty` + :func:`position_penalty` of the
    state ``s`` (NX_SL,) with load factor ``nz`` at ``t`` s (equal to rounding).  Every hinge
    ``((excess) / scale)^2`` is the residual ``max(excess, 0) / scale``; off the DEM the
    clearance residual is ``sqrt(off_dem_penalty)``."""
    rw = params.reward
    sc = rw.attitude_scale_rad
    r[0] = _excess(nz - rw.nz_max, rw.nz_scale)
    r[1] = _excess(rw.nz_min - nz, rw.nz_scale)
    r[2] = _excess(abs(s[sl.PHI]) - rw.max_bank_rad, sc)
    r[3] = _excess(abs(s[sl.THETA]) - rw.max_pitch_rad, sc)
    r[4] = _excess(s[sl.ALPHA] - rw.alpha_max_rad, sc)
    r[5] = _excess(rw.alpha_min_rad - s[sl.ALPHA], sc)
    r[6] = _excess(abs(s[sl.BETA]) - rw.max_sideslip_rad, sc)
    dem = params.terrain
    e, n, alt = grid_point(s[sl.PN], s[sl.PE], s[sl.H], params)
    re, rn, ra = reference_point(params.reference, t)
    dv = alt - ra
    r[7] = (e - re) / rw.horizontal_scale_m
    r[8] = (n - rn) / rw.horizontal_scale_m
    r[9] = dv / rw.vertical_scale_m
    r[10] = _excess(-dv - rw.below_ref_limit_m, rw.below_ref_scale_m)
    ground = surface_elevation(dem.z_m, dem.offset_m, dem.x0_m, dem.y0_m, dem.dx_m, dem.dy_m, e, n)
    if ground != ground:
        r[11] = math.sqrt(rw.off_dem_penalty)
    else:
        r[11] = _excess(rw.min_clearance_m - (alt - ground), rw.clearance_scale_m)
