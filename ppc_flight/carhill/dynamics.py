"""Car-up-the-hill dynamics (paper (19)-(20)) with the Euler scheme of Section 5.1, in numba.

Hill (19):  h(z) = z^2 + z (z < 0),  z / sqrt(1 + 5 z^2) (z >= 0);   h'(z) = 2z + 1 (z < 0),
(1 + 5 z^2)^(-3/2) (z >= 0).  Acceleration (20) with friction coefficient v:

    a = u / (m sqrt(1 + h'^2)) - g (h' + v s) / (1 + h'^2),   s = sign(z) ('position', as printed)
                                                                  or sign(zdot) ('coulomb').

Euler scheme as written: ``x_k = F x_{k-1} + G a`` with ``F = [[1, D], [0, 1]]``, ``G = [D^2/2, D]``
and ``a`` evaluated at ``x_{k-1}``; ``D = dt``.  Over one control interval the thrust u and the
friction v are held (v is drawn once per interval: Section 5.1, "a function of time").

All kernels read their settings from a :class:`CarParams` built by :func:`pack_params`, so every
configuration shares one compiled kernel.  Bound handling (per Euler step, ``bound_mode``):
``BOUND_NONE``, ``BOUND_REJECT`` (returns an infinite cost), ``BOUND_PENALTY`` (adds
``w * excursion^2``), ``BOUND_CLAMP`` (the box is a wall; the velocity into the wall is zeroed).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ppc_flight.util.jit import kernel

Z, ZDOT = range(2)    # state x = (z m, zdot m/s)
BOUND_NONE, BOUND_REJECT, BOUND_PENALTY, BOUND_CLAMP = range(4)
BOUND_MODES = {"none": BOUND_NONE, "reject": BOUND_REJECT, "penalty": BOUND_PENALTY,
               "clamp": BOUND_CLAMP}


class CarParams(NamedTuple):
    """Everything the car kernels read (all scalars).

    Euler scheme: ``dt_s`` [s], ``substeps`` per control interval, ``mass_kg``, ``g_mps2``,
    ``coulomb`` (friction sign(zdot); False: the printed sign(z)).  State box and its treatment:
    ``z_lo``, ``z_hi`` [m], ``zdot_lo``, ``zdot_hi`` [m/s], ``bound_mode`` (``BOUND_*``),
    ``penalty_weight``.  Reward (21): ``goal_z``, ``goal_zdot``, ``q_z``, ``q_zdot`` (diagonal Q).
    """

    dt_s: float
    substeps: int
    mass_kg: float
    g_mps2: float
    coulomb: bool
    z_lo: float
    z_hi: float
    zdot_lo: float
    zdot_hi: float
    bound_mode: int
    penalty_weight: float
    goal_z: float
    goal_zdot: float
    q_z: float
    q_zdot: float


def pack_params(model, reward, bound_mode: str, *, open_top: bool = False) -> CarParams:
    """The kernels' :class:`CarParams` from the model/reward configs and a bound treatment
    (a key of ``BOUND_MODES``); ``open_top`` drops the upper position bound (the planner's
    ``reward.box = "open_top"`` reading)."""
    return CarParams(
        dt_s=float(model.dt_s), substeps=int(model.substeps), mass_kg=float(model.mass_kg),
        g_mps2=float(model.g_mps2), coulomb=model.friction == "coulomb",
        z_lo=float(model.z_bounds[0]), z_hi=np.inf if open_top else float(model.z_bounds[1]),
        zdot_lo=float(model.zdot_bounds[0]), zdot_hi=float(model.zdot_bounds[1]),
        bound_mode=BOUND_MODES[bound_mode], penalty_weight=float(reward.penalty_weight),
        goal_z=float(reward.goal[0]), goal_zdot=float(reward.goal[1]), q_z=float(reward.q[0]),
        q_zdot=float(reward.q[1]))


def planner_params(cfg) -> CarParams:
    """The planner's :class:`CarParams` of a ``CarHillConfig``: its state box (``reward.box``)
    treated as ``reward.constraint`` says (the problem SAME and the DP horizon optimum solve)."""
    return pack_params(cfg.model, cfg.reward, cfg.reward.constraint,
                       open_top=cfg.reward.box == "open_top")


@kernel
def height(z):
    """h(z) of (19) [m]."""
    if z < 0.0:
        return z * z + z
    return z / np.sqrt(1.0 + 5.0 * z * z)


@kernel
def slope(z):
    """h'(z) of (19)."""
    if z < 0.0:
        return 2.0 * z + 1.0
    s = 1.0 + 5.0 * z * z
    return 1.0 / (s * np.sqrt(s))


@kernel
def acceleration(z, zd, u, fric, p):
    """zddot of (20) [m/s^2] for thrust ``u`` [N] and friction coefficient ``fric``; ``p.coulomb``
    selects sign(zdot) instead of the printed sign(z).

    Computed as ``a = (u/m) sqrt(1/d) - g (h'/d + fric s/d)``, ``d = 1 + h'^2``, where on the hill
    (z >= 0, ``h' = c^(-1/2)`` with ``c = (1 + 5 z^2)^3``) ``1/d = c/(c + 1)`` and ``h'/d =
    sqrt(c)/(c + 1)``: two square roots and one division on either side of z = 0, where the
    printed form takes two and three (the divisions and roots bound the replicate loop's speed).  Equal to the printed form with :func:`slope` to rounding (tests;
    also against :mod:`ppc_flight.carhill.numpy_reference`)."""
    hp_valley = 2.0 * z + 1.0
    s = 1.0 + 5.0 * z * z
    c = s * s * s
    valley = z < 0.0
    inv = 1.0 / (1.0 + hp_valley * hp_valley if valley else c + 1.0)
    inv_d = inv if valley else c * inv                              # 1 / (1 + h'^2)
    hp_inv_d = (hp_valley if valley else np.sqrt(c)) * inv          # h' / (1 + h'^2)
    sg = np.sign(zd) if p.coulomb else np.sign(z)
    return u * (1.0 / p.mass_kg) * np.sqrt(inv_d) - p.g_mps2 * (hp_inv_d + fric * sg * inv_d)


@kernel
def euler_step(z, zd, u, fric, p):
    """One Euler step ``x_k = F x_{k-1} + G a`` of length ``p.dt_s``; returns ``(z, zd)``."""
    dt = p.dt_s
    a = acceleration(z, zd, u, fric, p)
    return z + dt * zd + 0.5 * dt * dt * a, zd + dt * a


@kernel
def bound(z, zd, mode, p):
    """The state box of ``p`` after a step, treated per ``mode`` (``BOUND_*``): returns
    ``(z, zd, cost)``, cost ``inf`` if rejected, the penalty, or 0; clamping moves the state back
    into the box (a position excursion also stops the car).  Every treatment is computed and one
    selected, without branches (the excursions are 0 inside the box, where each treatment leaves
    the state as it is), so that a loop over replicates vectorises."""
    ez = max(z - p.z_hi, p.z_lo - z, 0.0)
    ezd = max(zd - p.zdot_hi, p.zdot_lo - zd, 0.0)
    penalty = p.penalty_weight * (ez * ez + ezd * ezd)
    rejection = np.inf if (ez > 0.0) | (ezd > 0.0) else 0.0
    cost = penalty if mode == BOUND_PENALTY else (rejection if mode == BOUND_REJECT else 0.0)
    clamp = mode == BOUND_CLAMP
    zd_stopped = 0.0 if ez > 0.0 else zd
    return (min(max(z, p.z_lo), p.z_hi) if clamp else z,
            min(max(zd_stopped, p.zdot_lo), p.zdot_hi) if clamp else zd, cost)


@kernel
def interval(z, zd, u, fric, p):
    """One control interval (``p.substeps`` Euler steps) from ``(z, zd)``; returns
    ``(z, zd, cost)`` where ``cost`` is the accumulated bound cost (``inf`` if rejected)."""
    cost = 0.0
    for _ in range(p.substeps):
        z, zd = euler_step(z, zd, u, fric, p)
        z, zd, c = bound(z, zd, p.bound_mode, p)
        cost += c
    return z, zd, cost


#: from how many replicates :func:`log_rewards` vectorises its Euler step (timed per call on the
#: hard config: the fused loop is faster for one or two replicates, the split loops from three on,
#: by about a fifth at 40)
SPLIT_LOOPS_FROM = 3


@kernel
def log_reward_kernel(x0, v, u, p, memo, out):
    """Horizon log-reward (21): ``out[b] = -sum_t (e_t' Q e_t + bound cost_t)``, ``e_t`` the state
    after interval t minus the goal.  ``x0`` ``(B, 2)``, ``v`` ``(B, N, 1)`` friction coefficients,
    ``u`` ``(N, 1)`` thrust, ``p`` a :class:`CarParams`, ``memo`` unused (``no_memo()``), ``out``
    ``(B,)``.  Satisfies the core's kernel contract (:func:`log_rewards` computes it)."""
    thrust = np.empty((u.shape[0], x0.shape[0]))
    for t in range(u.shape[0]):
        thrust[t] = u[t, 0]
    log_rewards(x0, v, thrust, p, out)


@kernel
def log_reward_each_kernel(x0, v, u, which, p, memo, out):
    """:func:`log_reward_kernel` with each replicate under its own control trajectory:
    ``out[b] = log r(c_b, u[which[b]])``, ``u`` ``(K, N, 1)``, ``which`` ``(B,)`` int64 (the
    core's ``kernel_each`` contract; a row gets the same bits as alone in
    :func:`log_reward_kernel`)."""
    thrust = np.empty((u.shape[1], x0.shape[0]))
    for t in range(u.shape[1]):
        for b in range(x0.shape[0]):
            thrust[t, b] = u[which[b], t, 0]
    log_rewards(x0, v, thrust, p, out)


@kernel(inline="always")
def log_rewards(x0, v, thrust, p, out):
    """The horizon log-rewards (21) of replicates ``x0`` ``(B, 2)``, ``v`` ``(B, N, 1)`` under
    the thrusts ``thrust`` ``(N, B)`` [N] (column b: replicate b's control trajectory) into
    ``out`` ``(B,)``.  The loop over replicates is innermost (structure of arrays,
    :func:`advance`)."""
    gz, gzd, qz, qzd = p.goal_z, p.goal_zdot, p.q_z, p.q_zdot
    n_b = x0.shape[0]
    z, zd = x0[:, Z].copy(), x0[:, ZDOT].copy()
    fric = v[:, :, 0].T.copy()
    total = np.zeros(n_b)
    for t in range(thrust.shape[0]):
        advance(z, zd, thrust[t], fric[t], p, total)
        for b in range(n_b):
            ez, ezd = z[b] - gz, zd[b] - gzd
            total[b] -= qz * ez * ez + qzd * ezd * ezd
    out[:] = total


@kernel(inline="always")
def advance(z, zd, u, fric, p, total):
    """One control interval of every row, in place: ``z``, ``zd`` ``(B,)`` the states, ``u``
    ``(B,)`` thrust [N], ``fric`` ``(B,)`` friction; ``total[b]`` ``(B,)`` is decreased by each
    Euler step's box cost (the numbers of :func:`interval`, row by row).  From
    :data:`SPLIT_LOOPS_FROM` rows on, the Euler step and the box are separate loops, so that
    LLVM vectorises the step (:mod:`ppc_flight.util.jit`); below, one loop keeps a row's state in
    registers between the two (the same numbers either way)."""
    n_b = z.shape[0]
    split = n_b >= SPLIT_LOOPS_FROM
    for _ in range(p.substeps):
        if split:
            for b in range(n_b):    # no branch on the box here: LLVM vectorises this loop
                z[b], zd[b] = euler_step(z[b], zd[b], u[b], fric[b], p)
            if p.bound_mode != BOUND_NONE:
                for b in range(n_b):
                    z[b], zd[b], c = bound(z[b], zd[b], p.bound_mode, p)
                    total[b] -= c
        else:
            for b in range(n_b):
                zn, zdn = euler_step(z[b], zd[b], u[b], fric[b], p)
                z[b], zd[b], c = bound(zn, zdn, p.bound_mode, p)
                total[b] -= c


@kernel
def step_batch(x, u, fric, p, out):
    """One control interval for each row: ``x`` ``(B, 2)``, ``u`` and ``fric`` ``(B,)``; writes the new
    states into ``out`` ``(B, 2)`` and returns the ``(B,)`` bound costs (:func:`interval`'s
    numbers, computed by :func:`advance`: the rows vectorise)."""
    z, zd = x[:, Z].copy(), x[:, ZDOT].copy()
    negated = np.zeros(x.shape[0])
    advance(z, zd, u, fric, p, negated)
    out[:, Z] = z
    out[:, ZDOT] = zd
    return 0.0 - negated    # exactly the sum of the costs (0.0, not -0.0, where there are none)


@kernel
def transition(x, u, v, p, out):
    """The batched step of :class:`~ppc_flight.core.system.SimulatedModel`: one control interval
    of each row, ``x`` ``(B, 2)``, thrust ``u`` ``(B, 1)``, friction ``v`` ``(B, 1)``, into ``out``
    ``(B, 2)`` (:func:`step_batch`'s numbers)."""
    step_batch(x, u[:, 0], v[:, 0], p, out)


@kernel
def trajectory(x0, u, fric, p):
    """States at every Euler step of a single rollout: ``x0`` ``(2,)``, ``u``/``fric`` ``(N,)``;
    returns ``(N * p.substeps + 1, 2)`` (bounds handled per ``p.bound_mode``; rejection is not
    applied)."""
    sub = p.substeps
    mode = BOUND_NONE if p.bound_mode == BOUND_REJECT else p.bound_mode
    out = np.empty((u.shape[0] * sub + 1, 2))
    out[0] = x0
    z, zd = x0[Z], x0[ZDOT]
    for t in range(u.shape[0]):
        for s in range(sub):
            z, zd = euler_step(z, zd, u[t], fric[t], p)
            z, zd, _ = bound(z, zd, mode, p)
            out[t * sub + s + 1, Z], out[t * sub + s + 1, ZDOT] = z, zd
    return out
