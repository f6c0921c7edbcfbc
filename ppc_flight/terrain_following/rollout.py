"""The planner's prediction model: sample-and-hold rollouts of the Stevens-Lewis F-16 with the
plant's actuators (paper Section 5.2.1).

Per RK4 step of ``dt_s`` (0.02 s): the actuators advance with the held command
(``actuator_row_step``), then one classical RK4 step of the Stevens-Lewis derivative with the
surfaces at their new positions and the row's mismatch biases (16 steps per 0.32 s interval).
The aileron and rudder deflections are multiplied by the row's control-power factors, and the
row's steady wind ``x[WIND]`` (north, east, down, ft/s) moves the aircraft with the air mass:
``pn += w_n dt``, ``pe += w_e dt``, ``h -= w_d dt`` after each RK4 step (the Stevens-Lewis
state is air-relative; zero wind changes no number).  With
``model.far_dt_s`` > 0 the intervals from ``model.far_from`` on (the far part of the horizon,
re-planned before it is flown) take RK4 steps of ``far_dt_s`` instead; 0 (the default) keeps
``dt_s`` throughout, with the same numbers as without the option.  With
``model.atmosphere = "frozen"`` the atmosphere is the one at ``x[H_ATM]`` for the whole horizon.

The structure path (:mod:`ppc_flight.terrain_following.problem`) rolls out the states a batch
shares (:func:`shared_states`) once; :func:`predict_batch` is the filter's deterministic
transition of a batch over one interval.
"""

from __future__ import annotations

import math

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.actuators import actuator_row_step, step_constants
from ppc_flight.terrain_following.state import (ACT_ELEVATOR, AILERON_POWER, BIAS_FIRST, H_ATM,
                                                N_BIAS, N_SURFACES, NX_SL, NX_TF, RUDDER_POWER,
                                                SPOOL_RATE, T_S, WIND)
from ppc_flight.util.jit import kernel


@kernel
def load_factor(x, xdot, g):
    """Normal load factor ``nz`` (g, +1 in level flight) of state ``x`` (13,) with derivative
    ``xdot`` (13,): ``-(body-z specific force) / g``, with ``wdot`` from ``VTdot, alphadot, betadot``."""
    vt = x[sl.VT]
    sa, ca = math.sin(x[sl.ALPHA]), math.cos(x[sl.ALPHA])
    sb, cb = math.sin(x[sl.BETA]), math.cos(x[sl.BETA])
    uu = vt * ca * cb
    vv = vt * sb
    wdot = xdot[sl.VT] * sa * cb + vt * (ca * cb * xdot[sl.ALPHA] - sa * sb * xdot[sl.BETA])
    fz = wdot - x[sl.Q] * uu + x[sl.P] * vv - g * math.cos(x[sl.THETA]) * math.cos(x[sl.PHI])
    return -fz / g


@kernel
def rollout(x_init, v_row, add_noise, u, ro, states, nz, surfaces, positions, start):
    """Sample-and-hold rollout of one row ``x_init`` (NX_TF,) under ``u`` (N, 4) with the
    :class:`RolloutParams` ``ro``: :func:`rollout_intervals` from ``start`` to the horizon's end."""
    rollout_intervals(x_init, v_row, add_noise, u, ro, states, nz, surfaces, positions, start,
                      u.shape[0])


@kernel
def rollout_intervals(x_init, v_row, add_noise, u, ro, states, nz, surfaces, positions, start,
                      stop):
    """Intervals ``start .. stop - 1`` of the sample-and-hold rollout of one row ``x_init``
    (NX_TF,) under ``u`` (N, 4) with the :class:`RolloutParams` ``ro``.

    Writes the Stevens-Lewis state at the control instants ``i = 1..N`` into ``states`` (N, NX_SL)
    (with ``v_row`` (N, 3) added to pn, pe, h at each instant when ``add_noise``), the actuator
    positions there into ``positions`` (N, 4), the load factor into ``nz`` (N,) and the final
    actuator positions into ``surfaces`` (N_SURFACES,).  ``start`` > 0 continues a rollout whose
    first ``start`` intervals are already in ``states`` and ``positions`` (those of a control
    sequence equal to ``u`` on them: prefix reuse, or the intervals before ``start`` of this very
    rollout); their ``nz`` are not written.  The numbers are the same as from ``start = 0``: the
    same operations from the same state.  ``surfaces`` are those at ``stop``.
    """
    model, act = ro.model, ro.actuators
    dt, steps, ail, rud = ro.dt_s, ro.steps, x_init[AILERON_POWER], x_init[RUDDER_POWER]
    bias = x_init[BIAS_FIRST:BIAS_FIRST + N_BIAS].copy()
    bias[SPOOL_RATE - BIAS_FIRST] = math.exp(bias[SPOOL_RATE - BIAS_FIRST])
    atm = sl.atmosphere(x_init[H_ATM] if ro.frozen_atmosphere else np.nan)
    wind_n, wind_e, wind_d = x_init[WIND[0]], x_init[WIND[1]], x_init[WIND[2]]
    pos = np.empty(sl.NU)
    if start == 0:
        x = x_init[:NX_SL].copy()
        pos[sl.THROTTLE] = u[0, sl.THROTTLE]
        for j in range(N_SURFACES):
            pos[sl.ELEVATOR + j] = x_init[ACT_ELEVATOR + j]
    else:
        x = states[start - 1].copy()
        for j in range(sl.NU):
            pos[j] = positions[start - 1, j]
    near_decay, near_step_max = np.empty(sl.NU), np.empty(sl.NU)    # the actuator constants
    far_decay, far_step_max = np.empty(sl.NU), np.empty(sl.NU)      # of dt_s and far_dt_s
    step_constants(dt, act.tau_s, act.rate, near_decay, near_step_max)
    step_constants(ro.far_dt_s, act.tau_s, act.rate, far_decay, far_step_max)
    ue = np.empty(sl.NU)
    work = np.empty((5, NX_SL))
    xd = np.empty(NX_SL)
    for i in range(start, stop):
        cmd = u[i]
        far = i >= ro.far_from
        dt_i, steps_i = (ro.far_dt_s, ro.far_steps) if far else (dt, steps)
        # whole arrays, not rows of one: a row view per RK4 step cost ~4 % of a rollout
        decay, step_max = (far_decay, far_step_max) if far else (near_decay, near_step_max)
        for _ in range(steps_i):
            actuator_row_step(pos, cmd, decay, step_max, act.lo, act.hi)
            ue[sl.THROTTLE] = pos[sl.THROTTLE]
            ue[sl.ELEVATOR] = pos[sl.ELEVATOR]
            ue[sl.AILERON] = pos[sl.AILERON] * ail
            ue[sl.RUDDER] = pos[sl.RUDDER] * rud
            sl.rk4_step(x, ue, model, dt_i, x, work, atm, bias)
            x[sl.PN] += wind_n * dt_i
            x[sl.PE] += wind_e * dt_i
            x[sl.H] -= wind_d * dt_i
        if add_noise:
            x[sl.PN] += v_row[i, 0]
            x[sl.PE] += v_row[i, 1]
            x[sl.H] += v_row[i, 2]
        for j in range(NX_SL):
            states[i, j] = x[j]
        for j in range(sl.NU):
            positions[i, j] = pos[j]
        sl.xdot_row(x, ue, model, xd, atm, bias)
        nz[i] = load_factor(x, xd, ro.g_fps2)
    for j in range(N_SURFACES):
        surfaces[j] = pos[sl.ELEVATOR + j]


@kernel
def shared_states(x):
    """The states a structure-path batch shares (row ``x`` (NX_TF,)): pn = pe = 0 and h at the
    atmosphere altitude ``x[H_ATM]``."""
    xn = x.copy()
    xn[sl.PN] = 0.0
    xn[sl.PE] = 0.0
    xn[sl.H] = x[H_ATM]
    return xn



@kernel
def predict_batch(x, u, params, per_row, out):
    """The deterministic transition of a batch over one control interval: ``x`` (B, NX_TF),
    ``u`` (4,) -> ``out`` (B, NX_TF) (no noise; time advanced; structure or general as the
    params say, like :func:`tf_log_reward`; ``per_row``: one rollout per row whatever the params
    say, for rows that differ in more than the navigation states)."""
    nb = x.shape[0]
    if nb == 0:
        return
    ro = params.rollout
    u1 = np.empty((1, sl.NU))
    for j in range(sl.NU):
        u1[0, j] = u[j]
    states = np.empty((1, NX_SL))
    positions = np.empty((1, sl.NU))
    nz = np.empty(1)
    surf = np.empty(N_SURFACES)
    dtc = ro.dt_s * ro.steps
    v0 = np.zeros((1, 3))
    if ro.structure and not per_row:
        xn = shared_states(x[0])
        rollout(xn, v0, False, u1, ro, states, nz, surf, positions, 0)
        for b in range(nb):
            for j in range(NX_TF):
                out[b, j] = x[b, j]
            for j in range(NX_SL):
                out[b, j] = states[0, j]
            out[b, sl.PN] = x[b, sl.PN] + states[0, sl.PN]
            out[b, sl.PE] = x[b, sl.PE] + states[0, sl.PE]
            out[b, sl.H] = x[b, sl.H] + states[0, sl.H] - xn[sl.H]
            for j in range(N_SURFACES):
                out[b, ACT_ELEVATOR + j] = surf[j]
            out[b, T_S] = x[b, T_S] + dtc
    else:
        for b in range(nb):
            rollout(x[b], v0, False, u1, ro, states, nz, surf, positions, 0)
            for j in range(NX_TF):
                out[b, j] = x[b, j]
            for j in range(NX_SL):
                out[b, j] = states[0, j]
            for j in range(N_SURFACES):
                out[b, ACT_ELEVATOR + j] = surf[j]
            out[b, T_S] = x[b, T_S] + dtc
