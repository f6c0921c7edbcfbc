r"""Smooth ground track: the DP polyline with every vertex replaced by its tangent circular arc.

At an interior vertex P_k between unit directions ``w_{k-1}`` and ``w_k`` turning by ``theta_k``
(signed, positive = right/clockwise), the arc of radius R starts ``t_k = R tan(|theta_k| / 2)`` before P_k and
ends ``t_k`` after it.  :mod:`~ppc_flight.terrain.lateral` guarantees ``t_k <= L / 2`` on both
adjacent segments, so arcs never overlap and the track is made of straight pieces and arcs of radius
R: its turn rate at ground speed V is 0 or exactly ``V / R``.  Arcs lie inside the polyline's convex
corners, hence inside the corridor.

The track is returned as nodes spaced at most ``max_step_m`` apart that include every arc's end
points, with the heading of the smooth curve at each node (rad, clockwise from grid north,
unwrapped), so that heading is exactly piecewise linear in distance between nodes.
"""

from __future__ import annotations

import math

import numpy as np


def fillet_track(vertices_m: np.ndarray, turn_radius_m: float, max_step_m: float):
    """Nodes of the filleted polyline.

    ``vertices_m`` is ``(K+1, 2)`` (east, north in m).  Returns ``(east_m, north_m, heading_rad)``,
    each ``(n,)``; heading = atan2(d east, d north), continuous (no 2 pi jumps).
    """
    p = np.asarray(vertices_m, dtype=np.float64)
    seg = np.diff(p, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    w = seg / length[:, None]
    heading = np.unwrap(np.arctan2(w[:, 0], w[:, 1]))
    turn = np.diff(heading)                        # (K-1,), positive = clockwise (right turn)
    tangent = turn_radius_m * np.tan(0.5 * np.abs(turn))
    start_cut = np.concatenate([[0.0], tangent])   # metres cut from each segment's start
    end_cut = np.concatenate([tangent, [0.0]])
    east, north, psi = [np.array([p[0, 0]])], [np.array([p[0, 1]])], [np.array([heading[0]])]
    for i in range(len(length)):
        a = p[i] + start_cut[i] * w[i]
        b = p[i + 1] - end_cut[i] * w[i]
        straight = length[i] - start_cut[i] - end_cut[i]
        n = max(1, int(math.ceil(straight / max_step_m)))
        f = np.arange(1, n + 1) / n
        east.append(a[0] + f * (b[0] - a[0]))
        north.append(a[1] + f * (b[1] - a[1]))
        psi.append(np.full(n, heading[i]))
        if i < len(turn) and turn[i] != 0.0:
            e, nn, h = _arc(b, heading[i], turn[i], turn_radius_m, max_step_m)
            east.append(e)
            north.append(nn)
            psi.append(h)
    return np.concatenate(east), np.concatenate(north), np.concatenate(psi)


def _arc(start: np.ndarray, heading0: float, turn: float, radius: float, max_step_m: float):
    """Arc nodes after ``start`` (excluded) turning by ``turn`` rad from ``heading0``."""
    n = max(1, int(math.ceil(radius * abs(turn) / max_step_m)))
    h = heading0 + turn * np.arange(1, n + 1) / n
    side = math.copysign(1.0, turn)                # +1: right turn (clockwise)
    # centre is to the right (clockwise) or left of the travel direction
    ce = start[0] + side * radius * math.cos(heading0)
    cn = start[1] - side * radius * math.sin(heading0)
    east = ce - side * radius * np.cos(h)
    north = cn + side * radius * np.sin(h)
    return east, north, h
