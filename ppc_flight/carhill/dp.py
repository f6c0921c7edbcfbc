"""Dynamic-programming reference for the deterministic car-up-the-hill problem (nominal friction).

Forward dynamic programming on a state lattice: the controls are discretised to ``levels`` values in
``[-u_max, u_max]``; stage by stage every kept state is propagated exactly (the same Euler kernel as
the planner) under every control level, the results are binned into lattice cells of size
``(dz, dzdot)``, and each cell keeps the single best state (highest accumulated log-reward; for
minimum time, the first found).  Every kept state is reached by a real control sequence from the
start, so the answers are *achievable*: the optimum found is a lower bound on the true optimum of
the discretised-control problem, and it converges as the lattice is refined (``grid_convergence``).
The state-constraint treatment is the planner's (``reward.constraint``); states outside the
lattice box are dropped.

Two questions (paper Section 5.1.2):

* :func:`horizon_optimum`: the global optimum of the first-horizon problem
  ``max_u log r(x0, u)`` with ``log r = -sum_t e_t' Q e_t`` over N intervals (21);
* :func:`minimum_time`: the minimum number of control intervals to bring the car from the start
  into the goal set ``|z - z_g| <= tol_z, |zdot - zdot_g| <= tol_zdot`` (checked at control
  instants), under the plant's dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppc_flight.carhill import dynamics
from ppc_flight.carhill.config import CarHillConfig
from ppc_flight.carhill.dynamics import Z, ZDOT
from ppc_flight.util.jit import kernel

LATTICE_Z = (-1.6, 1.6)
LATTICE_ZDOT = (-4.0, 4.0)


@kernel
def _stage(states, acc, controls, fric, p, z0, zd0, dz, dzd, nz, nzd, cell_best, keep_first):
    """Propagate ``states`` ``(n, 2)`` with accumulated log-rewards ``acc`` ``(n,)`` under every
    control (``p`` a :class:`~ppc_flight.carhill.dynamics.CarParams`); keep one state per lattice
    cell.  Returns (states, acc, parent, control index)."""
    n, m = states.shape[0], controls.shape[0]
    cand_x = np.empty((n * m, 2))
    cand_acc = np.empty(n * m)
    cand_parent = np.empty(n * m, dtype=np.int64)
    cand_ctrl = np.empty(n * m, dtype=np.int64)
    touched = np.empty(n * m, dtype=np.int64)
    n_touched = 0
    k = 0
    for i in range(n):
        for c in range(m):
            z, zd, cost = dynamics.interval(states[i, Z], states[i, ZDOT], controls[c], fric, p)
            if cost == np.inf:
                continue
            iz = int(np.floor((z - z0) / dz))
            izd = int(np.floor((zd - zd0) / dzd))
            if iz < 0 or iz >= nz or izd < 0 or izd >= nzd:
                continue
            ez, ezd = z - p.goal_z, zd - p.goal_zdot
            value = acc[i] - (p.q_z * ez * ez + p.q_zdot * ezd * ezd + cost)
            cell = iz * nzd + izd
            j = cell_best[cell]
            if j < 0:
                cell_best[cell] = k
                touched[n_touched] = cell
                n_touched += 1
            elif keep_first or value <= cand_acc[j]:
                continue
            else:
                k_old = j
                cand_x[k_old, Z], cand_x[k_old, ZDOT] = z, zd
                cand_acc[k_old] = value
                cand_parent[k_old] = i
                cand_ctrl[k_old] = c
                continue
            cand_x[k, Z], cand_x[k, ZDOT] = z, zd
            cand_acc[k] = value
            cand_parent[k] = i
            cand_ctrl[k] = c
            k += 1
    for t in range(n_touched):
        cell_best[touched[t]] = -1
    return cand_x[:k].copy(), cand_acc[:k].copy(), cand_parent[:k].copy(), cand_ctrl[:k].copy()


@kernel
def _in_goal(states, gz, gzd, tz, tzd):
    return (np.abs(states[:, Z] - gz) <= tz) & (np.abs(states[:, ZDOT] - gzd) <= tzd)


@dataclass(frozen=True)
class DPResult:
    """``value``: the optimum (log-reward, or seconds for minimum time); ``u`` ``(n, 1)``: an
    optimal control sequence; ``states`` ``(n + 1, 2)``: its trajectory at control instants;
    ``cells``: lattice size ``(nz, nzdot)``; ``levels``: number of control values."""

    value: float
    u: np.ndarray
    states: np.ndarray
    cells: tuple[int, int]
    levels: int


class _Lattice:
    def __init__(self, cfg: CarHillConfig, p: dynamics.CarParams, cells: tuple[int, int],
                 levels: int):
        self.p = p
        self.nz, self.nzd = cells
        self.dz = (LATTICE_Z[1] - LATTICE_Z[0]) / self.nz
        self.dzd = (LATTICE_ZDOT[1] - LATTICE_ZDOT[0]) / self.nzd
        self.controls = np.linspace(-cfg.model.u_max, cfg.model.u_max, levels)
        self.cell_best = np.full(self.nz * self.nzd, -1, dtype=np.int64)
        self.fric = cfg.model.friction_mean

    def stage(self, states, acc, keep_first):
        return _stage(states, acc, self.controls, self.fric, self.p, LATTICE_Z[0], LATTICE_ZDOT[0],
                      self.dz, self.dzd, self.nz, self.nzd, self.cell_best, keep_first)


def _backtrack(history, last_index, controls):
    """The control sequence ``(n, 1)`` that reached ``last_index`` of the last stage."""
    u, idx = [], last_index
    for parents, ctrls in reversed(history):
        u.append(controls[ctrls[idx]])
        idx = parents[idx]
    return np.array(u[::-1])[:, None]


def _rollout_states(cfg, x0, u, p):
    xs = [np.asarray(x0, dtype=float)]
    for t in range(u.shape[0]):
        z, zd, _ = dynamics.interval(xs[-1][Z], xs[-1][ZDOT], float(u[t, 0]),
                                      cfg.model.friction_mean, p)
        xs.append(np.array([z, zd]))
    return np.array(xs)


def horizon_optimum(cfg: CarHillConfig, x0=None, *, cells=(400, 400), levels=41) -> DPResult:
    """Global optimum of the deterministic N-interval horizon problem from ``x0`` (default: start)."""
    x0 = np.asarray(cfg.model.start if x0 is None else x0, dtype=float)
    p = dynamics.planner_params(cfg)
    lat = _Lattice(cfg, p, cells, levels)
    states, acc = x0[None].copy(), np.zeros(1)
    history = []
    for _ in range(cfg.planner.horizon):
        states, acc, parent, ctrl = lat.stage(states, acc, False)
        if states.shape[0] == 0:
            raise RuntimeError("no feasible trajectory on the DP lattice")
        history.append((parent, ctrl))
    best = int(np.argmax(acc))
    u = _backtrack(history, best, lat.controls)
    return DPResult(float(acc[best]), u, _rollout_states(cfg, x0, u, p), cells, levels)


def minimum_time(cfg: CarHillConfig, x0=None, *, cells=(400, 400), levels=41,
                 max_steps=100) -> DPResult:
    """Minimum time [s] from ``x0`` (default: start) into the goal set, under the plant dynamics
    (``model.plant_bounds``) with nominal friction; ``value`` is ``inf`` if not reached."""
    x0 = np.asarray(cfg.model.start if x0 is None else x0, dtype=float)
    e, (gz, gzd) = cfg.experiment, cfg.reward.goal
    p = dynamics.pack_params(cfg.model, cfg.reward, cfg.model.plant_bounds)
    lat = _Lattice(cfg, p, cells, levels)
    states, acc = x0[None].copy(), np.zeros(1)
    history = []
    for step in range(1, max_steps + 1):
        states, acc, parent, ctrl = lat.stage(states, acc, True)
        history.append((parent, ctrl))
        inside = np.flatnonzero(_in_goal(states, gz, gzd, e.goal_z_tol, e.goal_zdot_tol))
        if inside.size:
            u = _backtrack(history, int(inside[0]), lat.controls)
            return DPResult(step * cfg.model.control_interval_s, u,
                            _rollout_states(cfg, x0, u, p), cells, levels)
    return DPResult(np.inf, np.zeros((0, 1)), x0[None], cells, levels)


def grid_convergence(cfg: CarHillConfig, lattices=((100, 100, 21), (200, 200, 41), (400, 400, 41),
                                                    (800, 800, 81))) -> list[dict]:
    """Both DP answers on a sequence of refining lattices ``(nz, nzdot, levels)``."""
    rows = []
    for nz, nzd, levels in lattices:
        h = horizon_optimum(cfg, cells=(nz, nzd), levels=levels)
        t = minimum_time(cfg, cells=(nz, nzd), levels=levels)
        rows.append({"cells": [nz, nzd], "levels": levels, "horizon_log_reward": h.value,
                     "min_time_s": t.value})
    return rows
