"""Car-up-the-hill dynamics (paper (19)-(20)) with the Euler scheme of Section 5.1, in numba.

Hill (19):  h(z) = z^2 + z (z < 0),  z / sqrt(1 + 5 z^2) (z >= 0);   h'(z) = 2z + 1 (z < 0),
(1 + 5 z^2)^(-3/2) (z >= 0).  Acceleration (20) with friction coefficient v:

    a = u / (m sqrt(1 + h'^2)) - g (h' + v s) / (1 + h'^2),   s = sign(z) ('position', as printed)
                                                                  or sign(zdot) ('coulomb').

Euler scheme as written: ``x_k = F x_{k-1} + G a`` with ``F = [[1, D], [0, 1]]``, ``G = [D^2/2, D]``
and ``a`` evaluated at ``x_{k-1}``; ``D = dt``.  Over one control interval the thrust u and the
friction v are held (v is drawn once per interval: Section 5.1, "a function of time").

All kernels read their settings from a float64 parameter vector built by :func:`pack_params`
(indices ``P_*``), so every configuration shares one compiled kernel.  Bound handling (per Euler
step): 0 none, 1 reject (returns an infinite cost), 2 penalty (adds ``w * excursion^2``),
3 clamp (the box is a wall; the velocity into the wall is zeroed).
"""

from __future__ import annotations

import numpy as np
from numba import njit

P_DT, P_SUB, P_MASS, P_G, P_FRIC_MODE, P_ZLO, P_ZHI, P_ZDLO, P_ZDHI, P_BOUND, P_PEN_W, \
    P_GOAL_Z, P_GOAL_ZD, P_QZ, P_QZD = range(15)
N_PARAMS = 15
BOUND_MODES = {"none": 0, "reject": 1, "penalty": 2, "clamp": 3}
FRICTION_MODES = {"position": 0, "coulomb": 1}


def pack_params(model, reward, bound_mode: str) -> np.ndarray:
    """The ``(15,)`` parameter vector of the kernels from the model/reward configs."""
    p = np.zeros(N_PARAMS)
    p[P_DT], p[P_SUB], p[P_MASS], p[P_G] = model.dt_s, model.substeps, model.mass_kg, model.g_mps2
    p[P_FRIC_MODE] = FRICTION_MODES[model.friction]
    p[P_ZLO], p[P_ZHI] = model.z_bounds
    p[P_ZDLO], p[P_ZDHI] = model.zdot_bounds
    p[P_BOUND] = BOUND_MODES[bound_mode]
    p[P_PEN_W] = reward.penalty_weight
    p[P_GOAL_Z], p[P_GOAL_ZD] = reward.goal
    p[P_QZ], p[P_QZD] = reward.q
    return p


@njit(cache=True)
def height(z):
    """h(z) of (19) [m]."""
    if z < 0.0:
        return z * z + z
    return z / np.sqrt(1.0 + 5.0 * z * z)


@njit(cache=True)
def slope(z):
    """h'(z)."""
    if z < 0.0:
        return 2.0 * z + 1.0
    s = 1.0 + 5.0 * z * z
    return 1.0 / (s * np.sqrt(s))


@njit(cache=True)
def acceleration(z, zd, u, fric, mass, g, coulomb):
    """zddot of (20) [m/s^2] for thrust ``u`` [N] and friction coefficient ``fric``; ``coulomb``
    selects sign(zdot) instead of the printed sign(z)."""
    hp = slope(z)
    d = 1.0 + hp * hp
    s = np.sign(zd) if coulomb else np.sign(z)
    return u / (mass * np.sqrt(d)) - g * (hp + fric * s) / d


@njit(cache=True)
def euler_step(z, zd, u, fric, dt, mass, g, coulomb):
    """One Euler step ``x_k = F x_{k-1} + G a`` of length ``dt``; returns ``(z, zd)``."""
    a = acceleration(z, zd, u, fric, mass, g, coulomb)
    return z + dt * zd + 0.5 * dt * dt * a, zd + dt * a


@njit(cache=True)
def bound(z, zd, mode, zlo, zhi, zdlo, zdhi, weight):
    """The state box after a step (``mode`` = ``P_BOUND``): returns ``(z, zd, cost)``, cost ``inf``
    if rejected, the penalty, or 0; clamping moves the state back into the box."""
    if mode == 0.0 or (zlo <= z <= zhi and zdlo <= zd <= zdhi):
        return z, zd, 0.0
    ez = max(z - zhi, zlo - z, 0.0)
    ezd = max(zd - zdhi, zdlo - zd, 0.0)
    if mode == 1.0:
        return z, zd, np.inf
    if mode == 2.0:
        return z, zd, weight * (ez * ez + ezd * ezd)
    if ez > 0.0:
        z = min(max(z, zlo), zhi)
        zd = 0.0
    return z, min(max(zd, zdlo), zdhi), 0.0


@njit(cache=True)
def unpack(p):
    """The scalars of the Euler step and of the bound treatment from the parameter vector.

    Kernels read these into locals before their loops: a load from ``p`` inside a loop that
    stores into other float64 arrays cannot be hoisted (possible aliasing) and stops LLVM from
    vectorising the loop."""
    return ((p[P_DT], p[P_MASS], p[P_G], p[P_FRIC_MODE] == 1.0),
            (p[P_BOUND], p[P_ZLO], p[P_ZHI], p[P_ZDLO], p[P_ZDHI], p[P_PEN_W]))


@njit(cache=True)
def interval(z, zd, u, fric, p):
    """One control interval (``P_SUB`` Euler steps) from ``(z, zd)``; returns ``(z, zd, cost)``
    where ``cost`` is the accumulated bound cost (``inf`` if rejected)."""
    (dt, mass, g, coulomb), (mode, zlo, zhi, zdlo, zdhi, w) = unpack(p)
    cost = 0.0
    for _ in range(int(p[P_SUB])):
        z, zd = euler_step(z, zd, u, fric, dt, mass, g, coulomb)
        z, zd, c = bound(z, zd, mode, zlo, zhi, zdlo, zdhi, w)
        cost += c
    return z, zd, cost


@njit(cache=True)
def log_reward_kernel(x0, v, u, p, out):
    """Horizon log-reward (21): ``out[b] = -sum_t (e_t' Q e_t + bound cost_t)``, ``e_t`` the state
    after interval t minus the goal.  ``x0`` ``(B, 2)``, ``v`` ``(B, N, 1)`` friction coefficients,
    ``u`` ``(N, 1)`` thrust, ``out`` ``(B,)``.  Satisfies the core's kernel contract.  The loop over
    replicates is innermost (structure of arrays), which LLVM vectorises."""
    (dt, mass, g, coulomb), (mode, zlo, zhi, zdlo, zdhi, w) = unpack(p)
    gz, gzd, qz, qzd, n_sub = p[P_GOAL_Z], p[P_GOAL_ZD], p[P_QZ], p[P_QZD], int(p[P_SUB])
    n_b = x0.shape[0]
    z, zd = x0[:, 0].copy(), x0[:, 1].copy()
    fric = v[:, :, 0].T.copy()
    total = np.zeros(n_b)
    for t in range(u.shape[0]):
        ut = u[t, 0]
        for _ in range(n_sub):
            for b in range(n_b):
                zn, zdn = euler_step(z[b], zd[b], ut, fric[t, b], dt, mass, g, coulomb)
                z[b], zd[b], c = bound(zn, zdn, mode, zlo, zhi, zdlo, zdhi, w)
                total[b] -= c
        for b in range(n_b):
            ez, ezd = z[b] - gz, zd[b] - gzd
            total[b] -= qz * ez * ez + qzd * ezd * ezd
    out[:] = total


@njit(cache=True)
def step_batch(x, u, fric, p, out):
    """One control interval for each row: ``x`` ``(B, 2)``, ``u`` and ``fric`` ``(B,)``; writes the new
    states into ``out`` ``(B, 2)`` and returns the ``(B,)`` bound costs."""
    cost = np.empty(x.shape[0])
    for b in range(x.shape[0]):
        out[b, 0], out[b, 1], cost[b] = interval(x[b, 0], x[b, 1], u[b], fric[b], p)
    return cost


@njit(cache=True)
def trajectory(x0, u, fric, p):
    """States at every Euler step of a single rollout: ``x0`` ``(2,)``, ``u``/``fric`` ``(N,)``;
    returns ``(N * P_SUB + 1, 2)`` (bounds handled per ``P_BOUND``; rejection is not applied)."""
    sub = int(p[P_SUB])
    out = np.empty((u.shape[0] * sub + 1, 2))
    out[0] = x0
    z, zd = x0[0], x0[1]
    q = p.copy()
    q[P_SUB] = 1.0
    if q[P_BOUND] == 1.0:
        q[P_BOUND] = 0.0
    for t in range(u.shape[0]):
        for s in range(sub):
            z, zd, _ = interval(z, zd, u[t], fric[t], q)
            out[t * sub + s + 1, 0], out[t * sub + s + 1, 1] = z, zd
    return out
