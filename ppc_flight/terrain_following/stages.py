"""F-16 terrain following one control interval at a time, with its reward as residuals: the
problem's :class:`~ppc_flight.core.model.StagewiseModel`, for Gauss-Newton planners (iLQR,
:mod:`ppc_flight.baselines.ilqr`).

The **stage state** ``z`` ``(NZ_STAGE,)`` is what the sample-and-hold rollout carries from one
interval to the next: the Stevens-Lewis state (NX_SL: ft, rad, rad/s) and the four actuator
positions (throttle 0-1, elevator, aileron, rudder deg).  Everything else (the mismatch
parameters, the wind, the time origin, the control-power factors) is the replicate's state ``x``
``(NX_TF,)``.  An interval is :func:`~ppc_flight.terrain_following.rollout.rollout_intervals`
on the general path (the atmosphere at the row's own altitude; no position noise), so a chain of
:func:`stage_step` is the kernel's general-path rollout of ``x`` with ``v = 0``, number for
number, and the residuals (:func:`~ppc_flight.terrain_following.reward.instant_residuals`) square
and sum to its per-instant penalty.  The first interval starts from ``x`` (its actuator
positions; the throttle at its first command, as every rollout does).  A kernel on the structure
path with the live atmosphere approximates that rollout, so there the model is declared
``approximate``.
"""

from __future__ import annotations

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.core.model import StagewiseModel
from ppc_flight.terrain_following.reward import N_RESIDUALS, RESIDUAL_NAMES, instant_residuals
from ppc_flight.terrain_following.rollout import rollout_intervals
from ppc_flight.terrain_following.state import ACT_ELEVATOR, N_SURFACES, NX_SL, T_S
from ppc_flight.util.jit import kernel

#: the stage state's size: the Stevens-Lewis state and the four actuator positions
NZ_STAGE = NX_SL + sl.NU


@kernel
def stage_step(x, z, u, i, params, z_next, residuals):
    """Interval ``i`` of the rollout of replicate ``x`` (NX_TF,) for every row ``b``: from the
    stage state ``z[b]`` (NZ_STAGE,) under the held command ``u[b]`` (4,), into ``z_next[b]`` and
    the residuals of the instant ``i + 1`` into ``residuals[b]`` (N_RESIDUALS,).  Interval 0
    starts from ``x`` (``z`` is not read)."""
    ro = params.rollout
    n = i + 1
    states = np.empty((n, NX_SL))
    positions = np.empty((n, sl.NU))
    nz = np.empty(n)
    surfaces = np.empty(N_SURFACES)
    held = np.zeros((n, sl.NU))
    no_noise = np.zeros((n, 3))
    t = x[T_S] + ro.dt_s * ro.steps * n
    for b in range(z.shape[0]):
        if i > 0:
            for j in range(NX_SL):
                states[i - 1, j] = z[b, j]
            for j in range(sl.NU):
                positions[i - 1, j] = z[b, NX_SL + j]
        for j in range(sl.NU):
            held[i, j] = u[b, j]
        rollout_intervals(x, no_noise, False, held, ro, states, nz, surfaces, positions, i, n)
        for j in range(NX_SL):
            z_next[b, j] = states[i, j]
        for j in range(sl.NU):
            z_next[b, NX_SL + j] = positions[i, j]
        instant_residuals(states[i], nz[i], t, params, residuals[b])


def stage_start(x: np.ndarray) -> np.ndarray:
    """The stage state ``(NZ_STAGE,)`` of replicate ``x`` (NX_TF,) at the horizon's start (the
    throttle position is its first command's, set by the first interval)."""
    z = np.zeros(NZ_STAGE)
    z[:NX_SL] = x[:NX_SL]
    z[NX_SL + sl.ELEVATOR:NX_SL + sl.ELEVATOR + N_SURFACES] = x[ACT_ELEVATOR:ACT_ELEVATOR
                                                                + N_SURFACES]
    return z


def stagewise_model(params) -> StagewiseModel:
    """The :class:`StagewiseModel` of terrain following with the kernels' ``params``
    (:class:`~ppc_flight.terrain_following.params.TFParams`)."""

    def step(x, z, u, i):
        z = np.ascontiguousarray(z, dtype=np.float64)
        z_next = np.empty_like(z)
        residuals = np.empty((z.shape[0], N_RESIDUALS))
        stage_step(np.ascontiguousarray(x, dtype=np.float64), z,
                   np.ascontiguousarray(u, dtype=np.float64), int(i), params, z_next, residuals)
        return z_next, residuals

    # the stages are the general path; a kernel on the structure path with the live atmosphere
    # takes the atmosphere at the nominal altitude x[H_ATM] instead of the replicate's own
    # (problem module docstring), so it differs from the stages beyond rounding
    ro = params.rollout
    return StagewiseModel(nz=NZ_STAGE, nr=N_RESIDUALS, start=stage_start, step=step,
                          names=RESIDUAL_NAMES,
                          approximate=bool(ro.structure and not ro.frozen_atmosphere))
