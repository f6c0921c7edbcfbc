"""A straightforward vectorised-numpy implementation of the car log-reward (21) with dynamics
(19)-(20), written independently of the numba kernels: the benchmark's baseline and a test oracle.
Supports the 'none' and 'reject' bound treatments."""

from __future__ import annotations

import numpy as np

from ppc_flight.carhill.dynamics import Z, ZDOT


def log_reward_numpy(cfg, x0: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``x0`` ``(B, 2)``, ``v`` ``(B, N, 1)`` friction, ``u`` ``(N, 1)``; returns ``(B,)``."""
    m, r = cfg.model, cfg.reward
    z, zd = x0[:, Z].copy(), x0[:, ZDOT].copy()
    total = np.zeros(x0.shape[0])
    alive = np.ones(x0.shape[0], dtype=bool)
    dt = m.dt_s
    for t in range(u.shape[0]):
        for _ in range(m.substeps):
            s = 1.0 + 5.0 * z * z
            hp = np.where(z < 0, 2 * z + 1, 1.0 / (s * np.sqrt(s)))
            d = 1.0 + hp * hp
            sgn = np.sign(z) if m.friction == "position" else np.sign(zd)
            a = u[t, 0] / (m.mass_kg * np.sqrt(d)) - m.g_mps2 * (hp + v[:, t, 0] * sgn) / d
            z, zd = z + dt * zd + 0.5 * dt * dt * a, zd + dt * a
            if r.constraint == "reject":
                alive &= (z >= m.z_bounds[0]) & (z <= m.z_bounds[1]) & \
                         (zd >= m.zdot_bounds[0]) & (zd <= m.zdot_bounds[1])
        total -= r.q[0] * (z - r.goal[0]) ** 2 + r.q[1] * (zd - r.goal[1]) ** 2
    return np.where(alive, total, -np.inf)
