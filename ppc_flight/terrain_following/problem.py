"""F-16 terrain following as a PPC horizon problem (paper Section 5.2.1).

**State** of the planner and the filter, ``x`` ``(NX_TF,) = (18,)``::

    x[0:13]   Stevens-Lewis state [VT, alpha, beta, phi, theta, psi, P, Q, R, pn, pe, h, pow]
              (ft, rad, rad/s; pn/pe/h in the frame of ppc_flight.aircraft.frames, h up)
    x[13:16]  elevator, aileron, rudder actuator positions, deg (ppc_flight.aircraft.actuators)
    x[16]     time since the reference start, s
    x[17]     altitude of the atmosphere of the structure path, ft (the observed h at t_k)

Only ``pn, pe, h`` are uncertain (paper: every other state is observed exactly and deterministic),
so every row of a batch shares ``x[:9], x[12:18]`` (the filter builds them so) and differs only in
the navigation states.  **Disturbances** ``v`` ``(N, 3)``: position perturbations (north, east, up,
ft) ~ N(0, position_noise_var_ft2) added at the control instants ``t_k + 0.32 i``, ``i = 1..N``.
**Controls** ``u`` ``(N, 4)`` = [throttle 0-1, elevator, aileron, rudder deg] (sample-and-hold,
Stevens-Lewis limits), commands to the same first-order rate-limited actuators the plant uses.

**Rollout**: per RK4 step of ``dt_s`` (0.02 s): actuators advance with the held command
(``actuator_step``), then one classical RK4 step of the Stevens-Lewis derivative with the surfaces
at their new positions (16 steps per 0.32 s interval).  The aileron and rudder deflections are
multiplied by the calibration factors (control power of the stock f16; 1 for f16sl).

**Two replicate evaluations** (``model.replicates``):

* ``general``: one rollout per replicate; the noise is added to that rollout at each instant, and
  the atmosphere (density, Mach, thrust tables) is evaluated at the replicate's own altitude.
* ``structure``: with only positions perturbed and a flat earth, the derivative depends on
  position only through the altitude of the atmosphere.  One *nominal* rollout from the shared
  states (starting at altitude ``x[17]``, no noise) serves every replicate of the call; replicate
  ``b`` is at ``pos_b(i) = pos_b(0) + (pos_nom(i) - pos_nom(0)) + sum_{j<=i} v_b(j)``.  The
  approximation: the atmosphere is the nominal altitude's, not the replicate's.  Replicates differ
  by a few ft in altitude (filter spread ~2 ft, noise ~4 ft after 16 instants), where the density
  changes by ~1e-4 relative; measured in ``experiments/bench_f16_planner.py``.

**Memo** (structure path): within one SAME iteration the state sampler evaluates its proposals
under the current ``u`` and the control sampler the current replicates under a proposed ``u'``; the
current ``u`` is always one of the last two controls evaluated.  The kernel therefore keeps the
nominal rollouts of the last two (shared states, ``u``) pairs in a scratch tail of ``params`` and
reuses one when both are bitwise equal, so an iteration costs one rollout, not two.  A hit returns
exactly the numbers a recomputation would (tested), so the memo never changes a result; a pool
worker keeps its own.

With ``model.atmosphere = "frozen"`` both use the atmosphere at ``x[17]`` for the whole horizon,
and then they agree to round-off (tested).

**Reward**: :mod:`ppc_flight.terrain_following.config` (per control instant: reference deviation at the same
time, below-reference, load factor, bank/pitch/alpha/sideslip, ground clearance against the DEM).
The reference is held at its last point beyond its end.

All numbers the kernel needs are packed into one float64 ``params`` vector (header, reward,
terrain grid, actuators, Stevens-Lewis tables, reference), so a pool worker rebuilds the problem
from a pickle once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.actuators import ActuatorConfig, actuator_step
from ppc_flight.terrain_following.config import TFConfig
from ppc_flight.terrain.sampling import bilinear_elevation

NX_TF = 18
T_S = 16
H_ATM = 17
NAV = np.array([sl.PN, sl.PE, sl.H])
M_PER_FT = 0.3048

# ----------------------------------------------------------------------------- params layout
(_DT, _STEPS, _STRUCT, _FROZEN, _AIL, _RUD, _E0, _N0, _G, _REF_DT, _NREF,
 _HS, _VS, _BL, _BS, _NZMAX, _NZMIN, _NZS, _BANK, _PITCH, _AMIN, _AMAX, _BETA, _ATTS,
 _CLR, _CLRS, _OFFDEM, _NR, _NC, _TX0, _TY0, _TDX, _TDY,
 _OFF_Z, _OFF_ACT, _OFF_MODEL, _OFF_REF, _OFF_CACHE, _CACHE_N, _CLOCK) = range(40)
_HEADER = 40
_CACHE_SLOTS = 2


@njit(cache=True)
def _slot_size(n):
    """Memo slot: [last use, shared penalty, u (n*4), shared states key (NX_TF), states (n*13)]."""
    return 2 + 4 * n + NX_TF + 13 * n


def pack_params(config: TFConfig, terrain, ref_east_m: np.ndarray, ref_north_m: np.ndarray,
                ref_alt_m: np.ndarray, ref_dt_s: float, origin_east_m: float,
                origin_north_m: float, actuators: ActuatorConfig, aircraft: str) -> np.ndarray:
    """The kernel's ``(P,)`` parameter vector.  ``ref_*`` ``(n,)`` are the reference every
    ``ref_dt_s`` seconds from its start (metres in the terrain CRS); ``origin_*`` the frame origin
    (``pn = (north - origin_north) / 0.3048``)."""
    m, r = config.model, config.reward
    z, x0, y0, dx, dy = terrain.grid_args()
    scale = aircraft == "f16" and m.calibrate
    act = np.concatenate([actuators.tau_s_array(), actuators.rate_array(), actuators.lo_array(),
                          actuators.hi_array()])
    model = sl.model_vector(xcg=m.xcg)
    rad = math.radians
    head = np.zeros(_HEADER)
    head[[_DT, _STEPS, _STRUCT, _FROZEN, _AIL, _RUD, _E0, _N0, _G, _REF_DT, _NREF]] = [
        m.dt_s, m.steps_per_control, m.replicates == "structure", m.atmosphere == "frozen",
        m.f16_aileron_scale if scale else 1.0, m.f16_rudder_scale if scale else 1.0,
        origin_east_m, origin_north_m, sl.G_FPS2, ref_dt_s, ref_east_m.size]
    head[_HS:_OFFDEM + 1] = [
        r.horizontal_scale_m, r.vertical_scale_m, r.below_ref_limit_m, r.below_ref_scale_m,
        r.nz_max, r.nz_min, r.nz_scale, rad(r.max_bank_deg), rad(r.max_pitch_deg),
        rad(r.alpha_min_deg), rad(r.alpha_max_deg), rad(r.max_sideslip_deg),
        rad(r.attitude_scale_deg), r.min_clearance_m, r.clearance_scale_m, r.off_dem_penalty]
    head[[_NR, _NC, _TX0, _TY0, _TDX, _TDY]] = [z.shape[0], z.shape[1], x0, y0, dx, dy]
    head[_OFF_Z] = _HEADER
    head[_OFF_ACT] = head[_OFF_Z] + z.size
    head[_OFF_MODEL] = head[_OFF_ACT] + act.size
    head[_OFF_REF] = head[_OFF_MODEL] + model.size
    head[_OFF_CACHE] = head[_OFF_REF] + 3 * ref_east_m.size
    head[_CACHE_N] = m.horizon
    cache = np.zeros(_CACHE_SLOTS * _slot_size(m.horizon))
    cache[::_slot_size(m.horizon)] = -1.0    # empty slots
    return np.ascontiguousarray(np.concatenate([
        head, np.asarray(z, dtype=np.float64).ravel(), act, model, ref_east_m, ref_north_m,
        ref_alt_m, cache]))


# ----------------------------------------------------------------------------- dynamics
@njit(cache=True)
def load_factor(x, xdot, g):
    """Normal load factor ``nz`` (g, +1 in level flight) of state ``x`` (13,) with derivative
    ``xdot`` (13,): ``-(body-z specific force) / g``, with ``wdot`` from ``VTdot, alphadot, betadot``."""
    vt = x[0]
    sa, ca = math.sin(x[1]), math.cos(x[1])
    sb, cb = math.sin(x[2]), math.cos(x[2])
    uu = vt * ca * cb
    vv = vt * sb
    wdot = xdot[0] * sa * cb + vt * (ca * cb * xdot[1] - sa * sb * xdot[2])
    fz = wdot - x[7] * uu + x[6] * vv - g * math.cos(x[4]) * math.cos(x[3])
    return -fz / g


@njit(cache=True)
def rollout(x_init, v_row, add_noise, u, params, states, nz, surfaces):
    """Sample-and-hold rollout of one row ``x_init`` (NX_TF,) under ``u`` (N, 4).

    Writes the Stevens-Lewis state at the control instants ``i = 1..N`` into ``states`` (N, 13)
    (with ``v_row`` (N, 3) added to pn, pe, h at each instant when ``add_noise``), the load factor
    there into ``nz`` (N,) and the final actuator positions into ``surfaces`` (3,).
    """
    model = params[int(params[_OFF_MODEL]):int(params[_OFF_REF])]
    a = int(params[_OFF_ACT])
    tau, rate, lo, hi = params[a:a + 4], params[a + 4:a + 8], params[a + 8:a + 12], params[a + 12:a + 16]
    dt = params[_DT]
    steps = int(params[_STEPS])
    ail, rud, g = params[_AIL], params[_RUD], params[_G]
    h_atm = x_init[H_ATM] if params[_FROZEN] > 0.5 else np.nan
    x = x_init[:13].copy()
    pos = np.empty((1, 4))
    pos[0, 0] = u[0, 0]
    for j in range(3):
        pos[0, j + 1] = x_init[13 + j]
    cmd = np.empty((1, 4))
    ue = np.empty(4)
    work = np.empty((5, 13))
    xd = np.empty(13)
    for i in range(u.shape[0]):
        for j in range(4):
            cmd[0, j] = u[i, j]
        for _ in range(steps):
            pos = actuator_step(pos, cmd, dt, tau, rate, lo, hi)
            ue[0] = pos[0, 0]
            ue[1] = pos[0, 1]
            ue[2] = pos[0, 2] * ail
            ue[3] = pos[0, 3] * rud
            sl.rk4_step(x, ue, model, dt, x, work, h_atm)
        if add_noise:
            x[9] += v_row[i, 0]
            x[10] += v_row[i, 1]
            x[11] += v_row[i, 2]
        for j in range(13):
            states[i, j] = x[j]
        sl.xdot_row(x, ue, model, xd, h_atm)
        nz[i] = load_factor(x, xd, g)
    for j in range(3):
        surfaces[j] = pos[0, j + 1]


# ----------------------------------------------------------------------------- reward
@njit(cache=True)
def _hinge(excess, scale):
    return (excess / scale) ** 2 if excess > 0.0 else 0.0


@njit(cache=True)
def state_penalty(s, nz, params):
    """Load-factor and attitude hinges of one instant: ``s`` (13,) state, ``nz`` (g)."""
    c = _hinge(nz - params[_NZMAX], params[_NZS]) + _hinge(params[_NZMIN] - nz, params[_NZS])
    sc = params[_ATTS]
    c += _hinge(abs(s[3]) - params[_BANK], sc) + _hinge(abs(s[4]) - params[_PITCH], sc)
    c += _hinge(s[1] - params[_AMAX], sc) + _hinge(params[_AMIN] - s[1], sc)
    c += _hinge(abs(s[2]) - params[_BETA], sc)
    return c


@njit(cache=True)
def terrain_view(params):
    """The DEM grid packed into ``params``, as a ``(rows, cols)`` view."""
    oz, nr, nc = int(params[_OFF_Z]), int(params[_NR]), int(params[_NC])
    return params[oz:oz + nr * nc].reshape((nr, nc))


@njit(cache=True)
def position_penalty(pn, pe, h, t, params, z):
    """Reference deviation, below-reference and ground-clearance terms of one point
    (``pn, pe, h`` ft in the frame, ``t`` s since the reference start); ``z`` is
    :func:`terrain_view` of ``params`` (built once per kernel call, not per point)."""
    e = pe * M_PER_FT + params[_E0]
    n = pn * M_PER_FT + params[_N0]
    alt = h * M_PER_FT
    nref = int(params[_NREF])
    f = t / params[_REF_DT]
    k = int(math.floor(f))
    if k >= nref - 1:
        k, w = nref - 2, 1.0
    elif k < 0:
        k, w = 0, 0.0
    else:
        w = f - k
    o = int(params[_OFF_REF])
    re = params[o + k] + w * (params[o + k + 1] - params[o + k])
    o += nref
    rn = params[o + k] + w * (params[o + k + 1] - params[o + k])
    o += nref
    ra = params[o + k] + w * (params[o + k + 1] - params[o + k])
    dv = alt - ra
    c = ((e - re) ** 2 + (n - rn) ** 2) / params[_HS] ** 2 + (dv / params[_VS]) ** 2
    c += _hinge(-dv - params[_BL], params[_BS])
    ground = bilinear_elevation(z, params[_TX0], params[_TY0], params[_TDX], params[_TDY], e, n)
    if ground != ground:
        return c + params[_OFFDEM]
    return c + _hinge(params[_CLR] - (alt - ground), params[_CLRS])


@njit(cache=True)
def _memo_slot(xn, u, params):
    """Offset of the memo slot holding the nominal rollout of shared states ``xn`` under ``u``
    (bitwise equal), or -1."""
    n = u.shape[0]
    if n != int(params[_CACHE_N]):
        return -1
    size = _slot_size(n)
    for s in range(_CACHE_SLOTS):
        o = int(params[_OFF_CACHE]) + s * size
        if params[o] < 0.0:
            continue
        same = True
        for i in range(n):
            for j in range(4):
                if params[o + 2 + 4 * i + j] != u[i, j]:
                    same = False
        for j in range(NX_TF):
            if params[o + 2 + 4 * n + j] != xn[j]:
                same = False
        if same:
            params[_CLOCK] += 1.0
            params[o] = params[_CLOCK]
            return o
    return -1


@njit(cache=True)
def _memo_store(xn, u, states, shared, params):
    """Store a nominal rollout in the least recently used memo slot."""
    n = u.shape[0]
    if n != int(params[_CACHE_N]):
        return
    size = _slot_size(n)
    o = int(params[_OFF_CACHE])
    for s in range(1, _CACHE_SLOTS):
        os_ = int(params[_OFF_CACHE]) + s * size
        if params[os_] < params[o]:
            o = os_
    params[_CLOCK] += 1.0
    params[o] = params[_CLOCK]
    params[o + 1] = shared
    for i in range(n):
        for j in range(4):
            params[o + 2 + 4 * i + j] = u[i, j]
    for j in range(NX_TF):
        params[o + 2 + 4 * n + j] = xn[j]
    for i in range(n):
        for j in range(13):
            params[o + 2 + 4 * n + NX_TF + 13 * i + j] = states[i, j]


@njit(cache=True)
def tf_log_reward(x0, v, u, params, out):
    """``out[b] = log r((x0[b], v[b]), u)``: ``x0`` (B, NX_TF), ``v`` (B, N, 3), ``u`` (N, 4)."""
    nb = x0.shape[0]
    if nb == 0:
        return
    n = u.shape[0]
    dtc = params[_DT] * params[_STEPS]
    states = np.empty((n, 13))
    nz = np.empty(n)
    surf = np.empty(3)
    z = terrain_view(params)
    if params[_STRUCT] > 0.5:
        xn = x0[0].copy()
        xn[9] = 0.0
        xn[10] = 0.0
        xn[11] = x0[0, H_ATM]
        o = _memo_slot(xn, u, params)
        if o >= 0:
            base = o + 2 + 4 * n + NX_TF
            for i in range(n):
                for j in range(13):
                    states[i, j] = params[base + 13 * i + j]
            shared = params[o + 1]
        else:
            rollout(xn, v[0], False, u, params, states, nz, surf)
            shared = 0.0
            for i in range(n):
                shared += state_penalty(states[i], nz[i], params)
            _memo_store(xn, u, states, shared, params)
        for b in range(nb):
            c = shared
            dn, de, dh = x0[b, 9], x0[b, 10], x0[b, 11] - xn[11]
            for i in range(n):
                dn += v[b, i, 0]
                de += v[b, i, 1]
                dh += v[b, i, 2]
                c += position_penalty(states[i, 9] + dn, states[i, 10] + de, states[i, 11] + dh,
                                      x0[b, T_S] + dtc * (i + 1), params, z)
            out[b] = -c
    else:
        for b in range(nb):
            rollout(x0[b], v[b], True, u, params, states, nz, surf)
            c = 0.0
            for i in range(n):
                c += state_penalty(states[i], nz[i], params)
                c += position_penalty(states[i, 9], states[i, 10], states[i, 11],
                                      x0[b, T_S] + dtc * (i + 1), params, z)
            out[b] = -c


@njit(cache=True)
def predict_batch(x, u, params, out):
    """The deterministic transition of a batch over one control interval: ``x`` (B, NX_TF),
    ``u`` (4,) -> ``out`` (B, NX_TF) (no noise; time advanced; structure or general as the
    params say, like :func:`tf_log_reward`)."""
    nb = x.shape[0]
    if nb == 0:
        return
    u1 = np.empty((1, 4))
    for j in range(4):
        u1[0, j] = u[j]
    states = np.empty((1, 13))
    nz = np.empty(1)
    surf = np.empty(3)
    dtc = params[_DT] * params[_STEPS]
    v0 = np.zeros((1, 3))
    if params[_STRUCT] > 0.5:
        xn = x[0].copy()
        xn[9] = 0.0
        xn[10] = 0.0
        xn[11] = x[0, H_ATM]
        rollout(xn, v0, False, u1, params, states, nz, surf)
        for b in range(nb):
            for j in range(NX_TF):
                out[b, j] = x[b, j]
            for j in range(13):
                out[b, j] = states[0, j]
            out[b, 9] = x[b, 9] + states[0, 9]
            out[b, 10] = x[b, 10] + states[0, 10]
            out[b, 11] = x[b, 11] + states[0, 11] - xn[11]
            for j in range(3):
                out[b, 13 + j] = surf[j]
            out[b, T_S] = x[b, T_S] + dtc
    else:
        for b in range(nb):
            rollout(x[b], v0, False, u1, params, states, nz, surf)
            for j in range(NX_TF):
                out[b, j] = x[b, j]
            for j in range(13):
                out[b, j] = states[0, j]
            for j in range(3):
                out[b, 13 + j] = surf[j]
            out[b, T_S] = x[b, T_S] + dtc


class TerrainFollowingProblem:
    """The :class:`~ppc_flight.core.model.HorizonProblem` of F-16 terrain following; picklable.

    ``TerrainFollowingProblem(config, params)`` with ``params`` from :func:`pack_params` (see
    :func:`ppc_flight.terrain_following.flight.build_problem` for building it from a terrain and a reference).
    """

    nx = NX_TF
    nu = 4
    nv = 3
    kernel = staticmethod(tf_log_reward)

    def __init__(self, config: TFConfig, params: np.ndarray):
        self.config = config
        self.params = params
        self.horizon = config.model.horizon
        self.u_low = sl.U_MIN.copy()
        self.u_high = sl.U_MAX.copy()
        self._sd_ft = math.sqrt(config.model.position_noise_var_ft2)

    def sample_disturbances(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, N, 3)`` position perturbations (north, east, up, ft)."""
        return self._sd_ft * rng.standard_normal((n, self.horizon, 3))

    def predict(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Deterministic one-interval transition of ``x`` (B, NX_TF) under ``u`` (4,)."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        out = np.empty_like(x)
        predict_batch(x, np.ascontiguousarray(u, dtype=np.float64), self.params, out)
        return out

    def reference_at(self, t_s: float) -> np.ndarray:
        """The reference (east, north, alt m) at time ``t_s`` as the kernel sees it, (3,)."""
        p = self.params
        nref, o = int(p[_NREF]), int(p[_OFF_REF])
        grid = np.arange(nref) * p[_REF_DT]
        return np.array([np.interp(t_s, grid, p[o + i * nref:o + (i + 1) * nref]) for i in range(3)])

    def log_reward(self, x0: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``(B,)`` log-rewards (a convenience around the kernel)."""
        out = np.empty(x0.shape[0])
        self.kernel(np.ascontiguousarray(x0, dtype=np.float64),
                    np.ascontiguousarray(v, dtype=np.float64),
                    np.ascontiguousarray(u, dtype=np.float64), self.params, out)
        return out
