r"""Lateral path: exact dynamic programming over cross-sections of the corridor.

The straight line from A to B (length U) is the u axis; v is the lateral offset (positive to the
left).  Stage k = 0..K sits at ``u_k = k du`` (``du = U / K``), lateral nodes at ``v_j = j dv``,
``|j| <= J = floor(W / dv)`` for the corridor half-width W.  A path is a polyline through one node
per stage, starting and ending at ``j = 0`` (A and B).  The DP state at stage k is (node j, slope d
of the arriving segment, ``j_k - j_{k-1} = d``, ``|d| <= D``): the slope fixes the heading
``psi(d) = atan(d dv / du)`` relative to the line.  A vertex between slopes d and d' turns by
``theta = |psi(d') - psi(d)|`` and is allowed iff a circular arc of the turn radius R fits in half
of each adjacent segment,

    R tan(theta / 2) <= min(L(d), L(d')) / 2,       L(d) = sqrt(du^2 + (d dv)^2),

so that replacing every vertex by its tangent arc (:mod:`~ppc_flight.terrain.path`) gives a
smooth path whose turn rate never exceeds ``V / R``.  The stage cost is the exact mean of the
bilinear terrain over the segment times ``du`` (so the total is the integral of terrain elevation
over the along-line distance, and adding a constant to the terrain adds the same amount to every
path), plus a tie-breaking ``1e-6 * (L - du)`` that prefers the shorter of equal-elevation paths.
The recursion

    C_{k+1}(j + d', d') = min_{d : allowed(d, d')} C_k(j, d) + c_k(j, d')

is solved exactly in O(K (2J+1) (2D+1)^2) in numba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ppc_flight.errors import PPCInputError
from ppc_flight.terrain.sampling import segment_max_and_mean
from ppc_flight.util.memory import SHARE, available_bytes
from ppc_flight.util.memory import check_spacing
from ppc_flight.util.jit import kernel

#: tie-breaking cost per metre of path in excess of the along-line distance (m of elevation per m)
LENGTH_TIE_BREAK = 1e-6

#: memory of the DP per (stage, lateral node, slope): segment costs and totals (float64), the
#: back-pointers (int32) and the NaN masks
DP_BYTES_PER_NODE = 8 + 8 + 4 + 2 + 8

#: the largest lateral step and stage spacing (m): ReferenceConfig's ranges
MAX_LATERAL_STEP_M, MAX_STAGE_M = 10_000.0, 50_000.0


@dataclass(frozen=True)
class CorridorGrid:
    """Stages and lateral nodes of the corridor between ``a_m`` and ``b_m`` (local metres)."""

    a_m: tuple[float, float]
    b_m: tuple[float, float]
    n_stages: int          # K
    n_half: int            # J
    max_slope: int         # D
    stage_m: float         # du
    lateral_step_m: float  # dv
    corridor_m: float      # W, half-width (>= n_half * dv)

    @property
    def length_m(self) -> float:
        return math.hypot(self.b_m[0] - self.a_m[0], self.b_m[1] - self.a_m[1])

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors ``(u_hat, v_hat)`` (east, north components); v_hat is u_hat turned left."""
        u = (np.array(self.b_m) - np.array(self.a_m)) / self.length_m
        return u, np.array([-u[1], u[0]])

    def corridor_edges_m(self) -> np.ndarray:
        """``(2, 2, 2)``: [right, left] edge, [A end, B end], (east, north) of the corridor (m)."""
        side = np.array([-1.0, 1.0])[:, None] * self.corridor_m / self.lateral_step_m
        e, n = self.points(np.array([0.0, self.n_stages])[None, :], side)
        return np.stack([e, n], axis=-1)

    def points(self, k, j) -> tuple[np.ndarray, np.ndarray]:
        """East, north (m) of stage ``k``, lateral node ``j`` (broadcast arrays, may be fractional)."""
        u, v = self.axes
        along = np.asarray(k) * self.stage_m
        side = np.asarray(j) * self.lateral_step_m
        return (self.a_m[0] + along * u[0] + side * v[0], self.a_m[1] + along * u[1] + side * v[1])

    def heading_offsets_rad(self) -> np.ndarray:
        """``psi(d)`` for ``d = -D..D`` (rad, relative to the line, positive to the left)."""
        d = np.arange(-self.max_slope, self.max_slope + 1)
        return np.arctan2(d * self.lateral_step_m, self.stage_m)

    def segment_lengths_m(self) -> np.ndarray:
        """``L(d)`` for ``d = -D..D`` (m)."""
        d = np.arange(-self.max_slope, self.max_slope + 1)
        return np.hypot(self.stage_m, d * self.lateral_step_m)

    def allowed_turns(self, turn_radius_m: float) -> np.ndarray:
        """Boolean ``(2D+1, 2D+1)``: may a segment of slope d (row) be followed by slope d' (col)?"""
        psi = self.heading_offsets_rad()
        length = self.segment_lengths_m()
        theta = np.abs(psi[None, :] - psi[:, None])
        return turn_radius_m * np.tan(0.5 * theta) <= 0.5 * np.minimum(length[:, None], length[None, :])


def make_grid(a_m, b_m, corridor_m: float, lateral_step_m: float, stage_m: float,
              turn_radius_m: float, max_heading_offset_deg: float) -> CorridorGrid:
    """Corridor grid; ``stage_m = 0`` picks ``du ~ 2 sqrt(R dv)`` (about 4 slope steps per vertex).

    Raises PPCInputError when the corridor leaves no turn-feasible way off the straight line, and
    when the DP over the grid would not fit in memory (naming ``lateral_step_m`` or ``stage_m``
    and the finest spacing that fits).
    """
    length = math.hypot(b_m[0] - a_m[0], b_m[1] - a_m[1])
    if length < 2.0 * lateral_step_m:
        raise PPCInputError(f"start and end are only {length:.0f} m apart; the route must be at "
                            f"least {2 * lateral_step_m:.0f} m long")

    def dims(dv: float, stage: float) -> tuple[int, float, int, int]:
        target = stage if stage > 0.0 else 2.0 * math.sqrt(turn_radius_m * dv)
        n_stages = max(1, int(round(length / target)))
        du = length / n_stages
        n_half = int(math.floor(corridor_m / dv + 1e-9))
        max_slope = min(2 * n_half, int(math.floor(du * math.tan(math.radians(
            max_heading_offset_deg)) / dv + 1e-9)))
        return n_stages, du, n_half, max_slope

    def dp_bytes(dv: float, stage: float) -> float:
        n_stages, _, n_half, max_slope = dims(dv, stage)
        return DP_BYTES_PER_NODE * float(n_stages) * (2 * n_half + 1) * (2 * max_slope + 1)

    if stage_m > 0.0 and dp_bytes(lateral_step_m, 0.0) <= SHARE * available_bytes():
        # the default stage spacing would fit: a too small stage_m is to blame
        check_spacing("stage_m", stage_m, lambda du: dp_bytes(lateral_step_m, du),
                      hi=MAX_STAGE_M, what="the corridor DP")
    check_spacing("lateral_step_m", lateral_step_m, lambda dv: dp_bytes(dv, stage_m),
                  hi=MAX_LATERAL_STEP_M, what="the corridor DP")
    n_stages, du, n_half, max_slope = dims(lateral_step_m, stage_m)
    grid = CorridorGrid((float(a_m[0]), float(a_m[1])), (float(b_m[0]), float(b_m[1])),
                        n_stages, n_half, max_slope, du, lateral_step_m, float(corridor_m))
    if max_slope < 1 or n_stages < 2 or not _can_leave_line(grid.allowed_turns(turn_radius_m),
                                                            n_stages, max_slope):
        raise PPCInputError(
            f"corridor_m = {corridor_m:g} is too narrow for the turn limit: with turn radius "
            f"{turn_radius_m:.0f} m on a {du:.0f} m (along) x {lateral_step_m:.0f} m (lateral) grid "
            f"over {length:.0f} m no path can leave the straight line by one lateral step and stay in "
            f"the corridor; widen the corridor (>= {lateral_step_m:g} m), raise the turn rate or "
            f"lower the speed")
    return grid


def _can_leave_line(allowed: np.ndarray, n_stages: int, max_slope: int) -> bool:
    """Whether the path 0 -> +1 -> ... -> 0 (one step out, straight, one step back) is feasible."""
    out, flat, back = max_slope + 1, max_slope, max_slope - 1
    if n_stages == 2:
        return bool(allowed[out, back])
    return bool(allowed[out, flat] and allowed[flat, back])


@kernel
def segment_costs(z, x0, y0, dx, dy, ae, an, ue, un, ve, vn, du, dv, n_stages, n_half, max_slope):
    """Exact mean terrain (m) on every corridor segment: ``(K, 2J+1, 2D+1)`` array.

    Entry ``[k, J + j, D + d]`` is the segment from stage k node j to stage k+1 node j + d;
    ``inf`` where ``|j + d| > J`` (leaves the corridor), NaN where the terrain has no data.
    """
    nj = 2 * n_half + 1
    nd = 2 * max_slope + 1
    out = np.full((n_stages, nj, nd), np.inf)
    for k in range(n_stages):
        for jj in range(nj):
            j = jj - n_half
            e0 = ae + k * du * ue + j * dv * ve
            n0 = an + k * du * un + j * dv * vn
            for dd in range(nd):
                j1 = j + dd - max_slope
                if j1 < -n_half or j1 > n_half:
                    continue
                e1 = ae + (k + 1) * du * ue + j1 * dv * ve
                n1 = an + (k + 1) * du * un + j1 * dv * vn
                out[k, jj, dd] = segment_max_and_mean(z, x0, y0, dx, dy, e0, n0, e1, n1)[1]
    return out


@kernel
def corridor_dp(cost, allowed, n_half, max_slope):
    """Exact DP over the corridor; returns ``(j, total)``: node offsets ``(K+1,)`` and the optimum.

    ``cost`` is ``(K, 2J+1, 2D+1)`` per-segment cost (inf = forbidden), ``allowed`` the
    ``(2D+1, 2D+1)`` turn table.  The path starts and ends at ``j = 0``; the first slope is free.
    """
    n_stages, nj, nd = cost.shape
    value = np.full((nj, nd), np.inf)
    back = np.full((n_stages + 1, nj, nd), -1, dtype=np.int32)
    for dd in range(nd):
        jj = n_half + dd - max_slope
        if 0 <= jj < nj:
            value[jj, dd] = cost[0, n_half, dd]
    for k in range(1, n_stages):
        nxt = np.full((nj, nd), np.inf)
        for jj in range(nj):
            for din in range(nd):
                c0 = value[jj, din]
                if c0 == np.inf:
                    continue
                for dout in range(nd):
                    if not allowed[din, dout]:
                        continue
                    j1 = jj + dout - max_slope
                    if j1 < 0 or j1 >= nj:
                        continue
                    c = c0 + cost[k, jj, dout]
                    if c < nxt[j1, dout]:
                        nxt[j1, dout] = c
                        back[k + 1, j1, dout] = din
        value = nxt
    best = np.inf
    dbest = -1
    for dd in range(nd):
        if value[n_half, dd] < best:
            best = value[n_half, dd]
            dbest = dd
    path = np.zeros(n_stages + 1, dtype=np.int64)
    if dbest < 0:
        return path, best
    jj = n_half
    dd = dbest
    for k in range(n_stages, 0, -1):
        path[k] = jj - n_half
        prev = back[k, jj, dd]
        jj -= dd - max_slope
        dd = prev
    path[0] = jj - n_half
    return path, best


def optimise_lateral(terrain, grid: CorridorGrid, turn_radius_m: float):
    """Run the DP on ``terrain`` (a :class:`~ppc_flight.terrain.dem.Terrain`).

    Returns ``(j, mean_cost_m, straight_cost_m)``: node offsets ``(K+1,)`` and the path's and the
    straight line's mean terrain elevation over the along-line distance (m).  Raises PPCInputError
    when the terrain has no data somewhere inside the corridor.
    """
    u, v = grid.axes
    terrain_cost = segment_costs(*terrain.grid_args(), grid.a_m[0], grid.a_m[1], u[0], u[1],
                                 v[0], v[1], grid.stage_m, grid.lateral_step_m, grid.n_stages,
                                 grid.n_half, grid.max_slope)
    bad = np.argwhere(np.isnan(terrain_cost))
    if bad.size:
        k, jj, dd = bad[0]
        e, n = grid.points(k + 0.5, jj - grid.n_half + 0.5 * (dd - grid.max_slope))
        lon, lat = terrain.local_to_lonlat(e, n)
        raise PPCInputError(
            f"the DEM {terrain.source} has no data (nodata, or outside the DEM) inside the corridor "
            f"near lat {float(lat):.5f}, lon {float(lon):.5f} ({np.isnan(terrain_cost).sum()} of "
            f"{np.isfinite(terrain_cost).sum() + np.isnan(terrain_cost).sum()} segments); narrow "
            f"the corridor or move the route")
    excess = grid.segment_lengths_m() - grid.stage_m
    total = terrain_cost * grid.stage_m + LENGTH_TIE_BREAK * excess[None, None, :]
    j, _ = corridor_dp(total, grid.allowed_turns(turn_radius_m), grid.n_half, grid.max_slope)
    k = np.arange(grid.n_stages)
    path_cost = terrain_cost[k, j[:-1] + grid.n_half, np.diff(j) + grid.max_slope].mean()
    straight_cost = terrain_cost[:, grid.n_half, grid.max_slope].mean()
    return j, float(path_cost), float(straight_cost)
