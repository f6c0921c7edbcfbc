"""The car's dynamics (19)-(20) and its Euler scheme in CasADi symbols, for gradient NMPC.

The same equations as :mod:`ppc_flight.carhill.dynamics`, read from the same
:class:`~ppc_flight.carhill.dynamics.CarParams` (no constants of their own):

    h'(z) = 2z + 1 (z < 0),  (1 + 5 z^2)^(-3/2) (z >= 0)
    a     = u / (m sqrt(1 + h'^2)) - g (h' + v s) / (1 + h'^2),  s = sign(z) or sign(zdot)
    x_k   = F x_{k-1} + G a,  F = [[1, D], [0, 1]],  G = [D^2/2, D],  D = dt_s

held over ``substeps`` Euler steps per control interval.  The branches are CasADi ``if_else`` and
``sign`` (derivative 0), so the symbolic model equals the numba kernel to rounding
(``tests/test_baselines_nmpc.py`` checks 1e-12).

:func:`symbolic_model` is the horizon problem for gradient NMPC
(:class:`~ppc_flight.core.model.SymbolicModel`): the cost of (21) at the control instants, and the
state box as the kernel treats it (``reward.constraint``; ``reward.box = "open_top"`` drops
``z <= z_hi``):

* ``"reject"`` (log r = -inf outside): hard bounds on the state after *every* Euler step (the
  kernel rejects on any of them);
* ``"penalty"``: the kernel's own term ``penalty_weight * (ez^2 + ezd^2)`` per Euler step, in the
  cost (a squared hinge, continuously differentiable);
* ``"clamp"`` (the box is a wall): hard bounds as for ``"reject"``, so plans never touch the wall
  (on such plans the clamped and unclamped rewards are equal; plans that slide along the wall are
  excluded, which is conservative);
* ``"none"``: no state bounds.

CasADi is optional (``pip install casadi``); it is imported when a function here is first called,
so the package imports without it.
"""

from __future__ import annotations

import numpy as np

from ppc_flight.carhill.dynamics import BOUND_CLAMP, BOUND_PENALTY, BOUND_REJECT, CarParams
from ppc_flight.core.model import SymbolicModel


def casadi():
    """The ``casadi`` module, or an ImportError that says how to install it."""
    try:
        import casadi as ca
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("the NMPC baseline needs CasADi: pip install casadi") from exc
    return ca


def slope(z):
    """h'(z) of (19) for a CasADi expression ``z``."""
    ca = casadi()
    s = 1.0 + 5.0 * z * z
    return ca.if_else(z < 0.0, 2.0 * z + 1.0, 1.0 / (s * ca.sqrt(s)))


def acceleration(z, zd, u, fric, p: CarParams):
    """zddot of (20) [m/s^2]; ``p.coulomb`` selects sign(zdot) instead of the printed sign(z)."""
    ca = casadi()
    hp = slope(z)
    d = 1.0 + hp * hp
    s = ca.sign(zd) if p.coulomb else ca.sign(z)
    return u / (p.mass_kg * ca.sqrt(d)) - p.g_mps2 * (hp + fric * s) / d


def euler_step(z, zd, u, fric, p: CarParams):
    """One Euler step of length ``p.dt_s``; returns ``(z, zd)``."""
    dt = p.dt_s
    a = acceleration(z, zd, u, fric, p)
    return z + dt * zd + 0.5 * dt * dt * a, zd + dt * a


def box_excursion(z, zd, p: CarParams):
    """``(ez, ezd)``: how far ``(z, zd)`` lies outside the state box of ``p`` (0 inside), as the
    kernel's ``bound`` measures it; infinite bounds contribute nothing."""
    ca = casadi()

    def outside(x, lo, hi):
        e = 0.0
        if hi != float("inf"):
            e = ca.fmax(e, x - hi)
        if lo != -float("inf"):
            e = ca.fmax(e, lo - x)
        return e

    return outside(z, p.z_lo, p.z_hi), outside(zd, p.zdot_lo, p.zdot_hi)


def interval_function(p: CarParams):
    """The control interval as a CasADi ``Function`` ``(x (2), u, v) -> (x_next (2),
    substates (2, substeps), penalty)``: ``substates`` are the states after each Euler step (the
    last one is ``x_next``), ``penalty`` the kernel's ``penalty_weight * (ez^2 + ezd^2)`` summed
    over the steps (always computed; the caller adds it only for ``constraint = "penalty"``)."""
    ca = casadi()
    x, u, v = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("v")
    z, zd = x[0], x[1]
    subs, pen = [], 0.0
    for _ in range(p.substeps):
        z, zd = euler_step(z, zd, u, v, p)
        ez, ezd = box_excursion(z, zd, p)
        pen = pen + p.penalty_weight * (ez * ez + ezd * ezd)
        subs.append(ca.vertcat(z, zd))
    return ca.Function("car_interval", [x, u, v], [ca.vertcat(z, zd), ca.horzcat(*subs), pen],
                       ["x", "u", "v"], ["x_next", "substates", "penalty"])


def symbolic_model(p: CarParams, nominal_friction: float) -> SymbolicModel:
    """The car's horizon problem (:class:`~ppc_flight.core.model.SymbolicModel`) of the kernel's
    parameters ``p`` (module docstring), with ``nominal_friction`` for the nominal NLP."""
    ca = casadi()
    hard = p.bound_mode in (BOUND_REJECT, BOUND_CLAMP)
    penalised = p.bound_mode == BOUND_PENALTY
    f_int = interval_function(p)
    x, u, v = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("v")
    x_next, subs, pen = f_int(x, u, v)
    inside = ca.vec(subs[:, :-1]) if hard and p.substeps > 1 else ca.SX(0, 1)
    interval = ca.Function("car_nmpc_interval", [x, u, v],
                           [x_next, inside, pen if penalised else 0.0])
    goal, q = ca.DM([p.goal_z, p.goal_zdot]), ca.DM([p.q_z, p.q_zdot])
    e = x - goal
    node_cost = ca.Function("car_node_cost", [x], [ca.dot(q, e * e)])
    low = np.array([p.z_lo, p.zdot_lo]) if hard else np.full(2, -np.inf)
    high = np.array([p.z_hi, p.zdot_hi]) if hard else np.full(2, np.inf)
    return SymbolicModel(interval, node_cost, low, high, np.array([nominal_friction]))
