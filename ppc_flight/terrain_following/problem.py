"""F-16 terrain following as a PPC horizon problem (paper Section 5.2.1).

**State** of the planner and the filter, ``x`` ``(NX_TF,) = (18,)``, indices named::

    x[:NX_SL]     Stevens-Lewis state (sl.VT .. sl.POW: ft, rad, rad/s; sl.PN, sl.PE, sl.H in the
                  frame of ppc_flight.aircraft.frames, h up)
    x[SURFACES]   elevator, aileron, rudder actuator positions, deg (ACT_ELEVATOR, ACT_AILERON,
                  ACT_RUDDER; ppc_flight.aircraft.actuators)
    x[T_S]        time since the reference start, s
    x[H_ATM]      altitude of the atmosphere of the structure path, ft (the observed h at t_k)
    x[MISMATCH]   the model-mismatch parameters (MISMATCH_NAMES): corrections of the
                  Stevens-Lewis derivative (``sl.xdot_row(..., bias)``: axial and lift
                  specific-force biases, the lift's slope in alpha, a pitching-acceleration bias
                  and its slope in alpha, the log of the engine's spool-rate factor, roll damping) and the aileron and
                  rudder control-power factors (multiplying the deflections)

The paper's uncertain states are the navigation states ``x[NAV] = (pn, pe, h)`` (every other
state is observed exactly and deterministic).  The mismatch parameters are unknown too: the
filter estimates them (:mod:`~ppc_flight.terrain_following.filter`), and the replicates take them
from its posterior, each its own on the general path, the posterior mean on the structure path,
so that every row of a structure batch shares every state but the navigation states (the filter
and its samplers build them so).  **Disturbances** ``v`` ``(N, 3)``: position perturbations (north, east, up,
ft) ~ N(0, position_noise_var_ft2) added at the control instants ``t_k + 0.32 i``, ``i = 1..N``.
**Controls** ``u`` ``(N, 4)`` = [throttle 0-1, elevator, aileron, rudder deg] (sample-and-hold,
Stevens-Lewis limits), commands to the same first-order rate-limited actuators the plant uses.

**Rollout**: per RK4 step of ``dt_s`` (0.02 s): actuators advance with the held command
(``actuator_step``), then one classical RK4 step of the Stevens-Lewis derivative with the surfaces
at their new positions and the row's mismatch biases (16 steps per 0.32 s interval).  The aileron
and rudder deflections are multiplied by the row's control-power factors.  With
``model.far_dt_s`` > 0 the intervals from ``model.far_from`` on (the far part of the horizon,
re-planned before it is flown) take RK4 steps of ``far_dt_s`` instead; 0 (the default) keeps
``dt_s`` throughout, with the same numbers as without the option.

**Two replicate evaluations** (``model.replicates``):

* ``general``: one rollout per replicate; the noise is added to that rollout at each instant, and
  the atmosphere (density, Mach, thrust tables) is evaluated at the replicate's own altitude.
* ``structure``: with only positions perturbed and a flat earth, the derivative depends on
  position only through the altitude of the atmosphere.  One *nominal* rollout from the shared
  states (starting at altitude ``x[H_ATM]``, no noise) serves every replicate of the call; replicate
  ``b`` is at ``pos_b(i) = pos_b(0) + (pos_nom(i) - pos_nom(0)) + sum_{j<=i} v_b(j)``.  The
  approximation: the atmosphere is the nominal altitude's, not the replicate's.  Replicates differ
  by a few ft in altitude (filter spread ~2 ft, noise ~4 ft after 16 instants), where the density
  changes by ~1e-4 relative; measured in ``experiments/bench_f16_planner.py``.

**Memo** (structure path): within one SAME iteration the state sampler evaluates its proposals
under the current ``u`` and the control sampler the current replicates under a proposed ``u'``; the
current ``u`` is always one of the last two controls evaluated.  The kernel therefore keeps the
nominal rollouts of the last ``MEMO_SLOTS`` = 2 (shared states, ``u``) pairs in its
:class:`RolloutMemo` (owned by the evaluator: ``problem.new_memo()``; ``params`` is never written)
and reuses one when both are equal, so an iteration costs one rollout, not two.  **Prefix
reuse** (``model.reuse_prefix``): a block proposal changes the controls only from its first
perturbed interval on, so the memo also keeps each rollout's actuator positions and per-instant
state penalties, and a rollout under ``u'`` continues from the stored state at the end of the
longest run of leading intervals where ``u'`` agrees with a stored control: on average about
half of a rollout (the block's first index is uniform over the horizon).  A hit returns
exactly the numbers a recomputation would (tested), so the memo never changes a result; a pool
worker keeps its own.

**Anticipation** (issue 11, :class:`~ppc_flight.core.model.Anticipation`): the controls of the
chain's coming iterations are known for each outcome of the moves before them (the proposals of the
pre-drawn increments); the planner guesses the likely outcomes (a block move that starts late in the
horizon is mostly accepted, one that starts early mostly rejected:
:func:`~ppc_flight.core.same_kernels._guess_next`).  :func:`tf_anticipate` posts the nominal
rollouts of the next guesses as tasks on the memo's :class:`~ppc_flight.core.taskboard.TaskBoard`
(each with its inputs and the rest's rollout over the leading intervals it shares); helper threads
(:func:`tf_helper`) compute them earliest first, interval by interval, and give up a task as soon as
a move that ended otherwise than guessed makes it moot.  On a miss, :func:`tf_log_reward` takes a
finished task, computes an open one itself, or, while a helper is on it, works on the next open task
and pauses that (to be resumed by any thread) the moment the helper is done.  Each task is computed
by the same operations as the planner's own rollout, so a plan is bit-identical with any number of
helpers (tested).
**Early rejection**: every reward term is a non-negative cost, so the log-rewards of a rollout
only fall as it goes on.  With the helpers, the planner's own rollout of the proposal about to be
decided (:func:`_rollout_unless_rejected`) checks after each of its last intervals whether the
move is already rejected whatever the remaining instants add
(:func:`~ppc_flight.core.same_kernels.rejected_by`, with the move's uniform and the current
log-rewards from :func:`tf_anticipate`) and then stops, returning -inf: the same decision, so the
same chain (tested); on the bench's later horizon about 5 % of the planning time.

With ``model.atmosphere = "frozen"`` both use the atmosphere at ``x[H_ATM]`` for the whole horizon,
and then they agree to round-off (tested).

**Reward**: :mod:`ppc_flight.terrain_following.config` (per control instant: reference deviation at the same
time, below-reference, load factor, bank/pitch/alpha/sideslip, ground clearance against the DEM).
The reference is held at its last point beyond its end.

All numbers the kernels need are in one :class:`TFParams` (numba-compatible named tuples of
scalars and arrays: rollout settings with the actuators and the Stevens-Lewis model vector,
reward scales, the DEM grid, the reference), built by :func:`pack_params`; a pool worker rebuilds
the problem from a pickle once.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.actuators import ActuatorConfig, actuator_row_step, step_constants
from ppc_flight.core import taskboard
from ppc_flight.core.model import Anticipation
from ppc_flight.core.same_kernels import AcceptanceBound, rejected_by
from ppc_flight.core.taskboard import HELPER, MAIN, TASKS, TaskBoard, new_board
from ppc_flight.terrain_following.config import TFConfig
from ppc_flight.terrain.sampling import bilinear_elevation
from ppc_flight.util.jit import kernel

NX_SL = sl.NX
ACT_ELEVATOR, ACT_AILERON, ACT_RUDDER = NX_SL, NX_SL + 1, NX_SL + 2
N_SURFACES = 3
SURFACES = np.array([ACT_ELEVATOR, ACT_AILERON, ACT_RUDDER])
T_S = 16
H_ATM = 17
#: the mismatch parameters of the state, in this order (units in the names; the first six are the
#: ``bias`` of ``sl.xdot_row``, the last two factors on the aileron and rudder deflections)
MISMATCH_NAMES = ("axial_accel_fps2", "lift_accel_fps2", "lift_slope_fps2_per_rad",
                  "pitch_accel_radps2", "pitch_stiffness_per_s2", "log_spool_rate",
                  "roll_damping_per_s", "aileron_power", "rudder_power")
#: axis labels (with units) of the mismatch parameters, for figures
MISMATCH_LABELS = ("axial bias, ft/s$^2$", "lift bias, ft/s$^2$", "lift slope, ft/s$^2$/rad",
                   "pitch bias, rad/s$^2$", "pitch stiffness, 1/s$^2$", "log spool-rate factor",
                   "roll damping, 1/s", "aileron power", "rudder power")
MISMATCH = np.arange(18, 18 + len(MISMATCH_NAMES))
#: the model-correction terms (``sl.xdot_row``'s ``bias``) and the control-power factors
BIAS_FIRST, N_BIAS = 18, 7
SPOOL_RATE = 23
AILERON_POWER, RUDDER_POWER = 25, 26
NX_TF = 27
NAV = np.array([sl.PN, sl.PE, sl.H])
M_PER_FT = 0.3048
MEMO_SLOTS = 2


# ----------------------------------------------------------------------------- parameters
class Actuators(NamedTuple):
    """The first-order rate-limited actuators (:class:`ActuatorConfig`), each ``(4,)`` in the order
    of ``u``: time constants ``tau_s`` s, ``rate`` limits per s, position limits ``lo``, ``hi``."""

    tau_s: np.ndarray
    rate: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


class RolloutParams(NamedTuple):
    """The planner's model: RK4 step ``dt_s`` s, ``steps`` per control interval, and from
    interval ``far_from`` on ``far_dt_s`` s and ``far_steps`` (module docstring; the same as
    ``dt_s`` and ``steps`` when the option is off), ``structure`` (replicates = 'structure'),
    ``frozen_atmosphere``, ``reuse_prefix`` (the memo's prefix reuse, module docstring),
    ``g_fps2``, the Stevens-Lewis ``model`` vector ``(sl.MODEL_SIZE,)`` and the ``actuators``
    (the mismatch parameters are in the state)."""

    dt_s: float
    steps: int
    far_from: int
    far_dt_s: float
    far_steps: int
    structure: bool
    frozen_atmosphere: bool
    reuse_prefix: bool
    g_fps2: float
    model: np.ndarray
    actuators: Actuators


class RewardParams(NamedTuple):
    """The penalty scales and limits of :class:`~ppc_flight.terrain_following.config` ``reward``
    (angles converted to rad): deviation scales m, below-reference allowance and scale m, load
    factor limits and scale g, attitude limits and scale rad, ground clearance and scale m, the
    off-DEM penalty."""

    horizontal_scale_m: float
    vertical_scale_m: float
    below_ref_limit_m: float
    below_ref_scale_m: float
    nz_max: float
    nz_min: float
    nz_scale: float
    max_bank_rad: float
    max_pitch_rad: float
    alpha_min_rad: float
    alpha_max_rad: float
    max_sideslip_rad: float
    attitude_scale_rad: float
    min_clearance_m: float
    clearance_scale_m: float
    off_dem_penalty: float


class DemGrid(NamedTuple):
    """The DEM as :func:`~ppc_flight.terrain.sampling.bilinear_elevation` reads it: ``z_m``
    ``(rows, cols)`` elevation m (NaN nodata), grid origin ``x0_m``, ``y0_m`` and cell sizes
    ``dx_m``, ``dy_m`` in the terrain CRS."""

    z_m: np.ndarray
    x0_m: float
    y0_m: float
    dx_m: float
    dy_m: float


class Reference(NamedTuple):
    """The reference every ``dt_s`` seconds from its start: ``east_m``, ``north_m``, ``alt_m``
    ``(n,)`` in the terrain CRS (held at the last point beyond the end)."""

    dt_s: float
    east_m: np.ndarray
    north_m: np.ndarray
    alt_m: np.ndarray


class TFParams(NamedTuple):
    """Everything the terrain-following kernels read (:func:`pack_params`); ``origin_*_m`` is the
    frame origin in the terrain CRS (``pn = (north - origin_north_m) / M_PER_FT``)."""

    rollout: RolloutParams
    reward: RewardParams
    terrain: DemGrid
    reference: Reference
    origin_east_m: float
    origin_north_m: float


def pack_params(config: TFConfig, terrain, ref_east_m: np.ndarray, ref_north_m: np.ndarray,
                ref_alt_m: np.ndarray, ref_dt_s: float, origin_east_m: float,
                origin_north_m: float, actuators: ActuatorConfig, aircraft: str) -> TFParams:
    """The kernels' :class:`TFParams`.  ``ref_*`` ``(n,)`` are the reference every ``ref_dt_s``
    seconds from its start (metres in the terrain CRS); ``origin_*`` the frame origin."""
    m, r = config.model, config.reward
    z, x0, y0, dx, dy = terrain.grid_args()
    ref = Reference(float(ref_dt_s), *(np.array(a, dtype=np.float64)
                                       for a in (ref_east_m, ref_north_m, ref_alt_m)))
    if not ref.east_m.ndim == 1 or not ref.east_m.shape == ref.north_m.shape == ref.alt_m.shape \
            or ref.east_m.size < 2:
        raise ValueError("ref_east_m, ref_north_m, ref_alt_m must be (n,) arrays of one size n >= 2")
    rad = math.radians
    return TFParams(
        rollout=RolloutParams(
            dt_s=float(m.dt_s), steps=int(m.steps_per_control),
            far_from=int(m.far_from) if m.far_dt_s > 0.0 else int(m.horizon),
            far_dt_s=float(m.far_dt_s) if m.far_dt_s > 0.0 else float(m.dt_s),
            far_steps=int(m.far_steps_per_control),
            structure=m.replicates == "structure", frozen_atmosphere=m.atmosphere == "frozen",
            reuse_prefix=bool(m.reuse_prefix), g_fps2=float(sl.G_FPS2),
            model=np.array(sl.model_vector(xcg=m.xcg)),
            actuators=Actuators(actuators.tau_s_array(), actuators.rate_array(),
                                actuators.lo_array(), actuators.hi_array())),
        reward=RewardParams(*(float(value) for value in (
            r.horizontal_scale_m, r.vertical_scale_m, r.below_ref_limit_m, r.below_ref_scale_m,
            r.nz_max, r.nz_min, r.nz_scale, rad(r.max_bank_deg), rad(r.max_pitch_deg),
            rad(r.alpha_min_deg), rad(r.alpha_max_deg), rad(r.max_sideslip_deg),
            rad(r.attitude_scale_deg), r.min_clearance_m, r.clearance_scale_m,
            r.off_dem_penalty))),
        terrain=DemGrid(np.ascontiguousarray(z, dtype=np.float64), float(x0), float(y0),
                        float(dx), float(dy)),
        reference=ref, origin_east_m=float(origin_east_m), origin_north_m=float(origin_north_m))


def planner_state(x_sl: np.ndarray, surfaces_deg: np.ndarray, t_s: float,
                  mismatch: np.ndarray) -> np.ndarray:
    """One state row ``(NX_TF,)`` from its parts (module docstring): the Stevens-Lewis state
    ``x_sl`` (NX_SL,), the elevator/aileron/rudder actuator positions ``surfaces_deg`` (3,), the
    time ``t_s`` since the reference start and the ``mismatch`` parameters (9,); the atmosphere
    altitude is ``x_sl``'s."""
    x = np.empty(NX_TF)
    x[:NX_SL] = x_sl
    x[SURFACES] = surfaces_deg
    x[T_S] = t_s
    x[H_ATM] = x_sl[sl.H]
    x[MISMATCH] = mismatch
    return x


def mismatch_prior_mean(config: TFConfig, aircraft: str) -> np.ndarray:
    """``(9,)`` prior means of the mismatch parameters (MISMATCH_NAMES): no corrections but the
    stock f16's calibrated engine spool rate, aileron and rudder control power
    (``model.calibrate``); the book's model (f16sl, or no calibration) otherwise."""
    m = config.model
    mean = np.zeros(len(MISMATCH_NAMES))
    mean[AILERON_POWER - BIAS_FIRST] = mean[RUDDER_POWER - BIAS_FIRST] = 1.0
    if aircraft == "f16" and m.calibrate:
        mean[SPOOL_RATE - BIAS_FIRST] = math.log(m.f16_spool_rate_factor)
        mean[AILERON_POWER - BIAS_FIRST] = m.f16_aileron_scale
        mean[RUDDER_POWER - BIAS_FIRST] = m.f16_rudder_scale
    return mean


#: the record :class:`Anticipated` keeps an :class:`~ppc_flight.core.same_kernels.AcceptanceBound`
#: in between the two kernels (a NamedTuple cannot be written in place)
PENDING_BOUND = np.dtype([("active", np.bool_), ("beta", np.float64), ("log_u", np.float64),
                          ("lr_sum", np.float64)])


class Anticipated(NamedTuple):
    """Nominal rollouts computed ahead of the planner (module docstring, *Anticipation*): the
    :class:`~ppc_flight.core.taskboard.TaskBoard` ``board`` of T tasks and, per task ``t``, its
    inputs, the shared states ``key[t]`` ``(NX_TF,)`` and control ``control[t]`` ``(N, 4)``; its
    ``prefix[t]`` leading intervals copied from the resting chain's rollout and its ``progress[t]``
    (int64, the next interval to compute: a task may be paused and resumed by another thread); its
    results as in :class:`RolloutMemo` (``states`` ``(T, N, NX_SL)``, ``positions`` ``(T, N, 4)``,
    ``penalty`` ``(T, N)``, ``shared`` ``(T,)``) and the load factors ``nz`` ``(T, N)``;
    ``bound`` ``(1,)`` of :data:`PENDING_BOUND`: the
    :class:`~ppc_flight.core.same_kernels.AcceptanceBound` of the next evaluation, ``active``
    from :func:`tf_anticipate` until :func:`tf_log_reward` has used it once."""

    board: TaskBoard
    key: np.ndarray
    control: np.ndarray
    prefix: np.ndarray
    progress: np.ndarray
    states: np.ndarray
    positions: np.ndarray
    nz: np.ndarray
    penalty: np.ndarray
    shared: np.ndarray
    bound: np.ndarray


class RolloutMemo(NamedTuple):
    """The structure path's memo (module docstring): ``MEMO_SLOTS`` nominal rollouts for a horizon
    of N intervals.  ``clock`` ``(1,)`` int64 the last time stamp handed out; per slot ``s``:
    ``last_use[s]`` (int64, -1 while empty), the shared states ``key[s]`` ``(NX_TF,)`` and control
    ``u[s]`` ``(N, 4)`` it was computed for, its ``states[s]`` ``(N, NX_SL)`` and actuator
    ``positions[s]`` ``(N, 4)`` at the control instants, the state penalty ``penalty[s]`` ``(N,)``
    of each instant and their sum ``shared[s]``; ``anticipated`` the rollouts helper threads
    compute ahead (:class:`Anticipated`)."""

    clock: np.ndarray
    last_use: np.ndarray
    key: np.ndarray
    u: np.ndarray
    states: np.ndarray
    positions: np.ndarray
    penalty: np.ndarray
    shared: np.ndarray
    anticipated: Anticipated


def new_memo(horizon: int) -> RolloutMemo:
    """An empty :class:`RolloutMemo` for ``horizon`` control intervals."""
    tasks = TASKS
    anticipated = Anticipated(
        board=new_board(tasks), key=np.zeros((tasks, NX_TF)), control=np.zeros((tasks, horizon, sl.NU)),
        prefix=np.zeros(tasks, dtype=np.int64), progress=np.zeros(tasks, dtype=np.int64),
        states=np.zeros((tasks, horizon, NX_SL)), positions=np.zeros((tasks, horizon, sl.NU)),
        nz=np.zeros((tasks, horizon)), penalty=np.zeros((tasks, horizon)), shared=np.zeros(tasks),
        bound=np.zeros(1, dtype=PENDING_BOUND))
    return RolloutMemo(clock=np.zeros(1, dtype=np.int64),
                       last_use=np.full(MEMO_SLOTS, -1, dtype=np.int64),
                       key=np.zeros((MEMO_SLOTS, NX_TF)), u=np.zeros((MEMO_SLOTS, horizon, sl.NU)),
                       states=np.zeros((MEMO_SLOTS, horizon, NX_SL)),
                       positions=np.zeros((MEMO_SLOTS, horizon, sl.NU)),
                       penalty=np.zeros((MEMO_SLOTS, horizon)), shared=np.zeros(MEMO_SLOTS),
                       anticipated=anticipated)


# ----------------------------------------------------------------------------- dynamics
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
def _shared_states(x):
    """The states a structure-path batch shares (row ``x`` (NX_TF,)): pn = pe = 0 and h at the
    atmosphere altitude ``x[H_ATM]``."""
    xn = x.copy()
    xn[sl.PN] = 0.0
    xn[sl.PE] = 0.0
    xn[sl.H] = x[H_ATM]
    return xn


# ----------------------------------------------------------------------------- reward
@kernel
def _hinge(excess, scale):
    return (excess / scale) ** 2 if excess > 0.0 else 0.0


@kernel
def state_penalty(s, nz, rw):
    """Load-factor and attitude hinges of one instant: ``s`` (NX_SL,) state, ``nz`` (g),
    ``rw`` the :class:`RewardParams`."""
    c = _hinge(nz - rw.nz_max, rw.nz_scale) + _hinge(rw.nz_min - nz, rw.nz_scale)
    sc = rw.attitude_scale_rad
    c += _hinge(abs(s[sl.PHI]) - rw.max_bank_rad, sc) + _hinge(abs(s[sl.THETA]) - rw.max_pitch_rad, sc)
    c += _hinge(s[sl.ALPHA] - rw.alpha_max_rad, sc) + _hinge(rw.alpha_min_rad - s[sl.ALPHA], sc)
    c += _hinge(abs(s[sl.BETA]) - rw.max_sideslip_rad, sc)
    return c


@kernel
def shared_penalty(states, nz, rw, penalty, start):
    """The structure path's shared term: :func:`state_penalty` of instants ``start .. N - 1``
    into ``penalty`` (N,) (the earlier ones are already there) and the sum over all N, in order."""
    shared = 0.0
    for i in range(states.shape[0]):
        if i >= start:
            penalty[i] = state_penalty(states[i], nz[i], rw)
        shared += penalty[i]
    return shared


@kernel
def _lerp(a, k, w):
    return a[k] + w * (a[k + 1] - a[k])


@kernel(inline="always")
def position_penalty(pn, pe, h, t, params):
    """Reference deviation, below-reference and ground-clearance terms of one point
    (``pn, pe, h`` ft in the frame, ``t`` s since the reference start; ``params`` a
    :class:`TFParams`).  Inlined into the kernels (numba IR): a call per point that passes the
    whole ``params`` by value cost ~8 % of a SAME iteration."""
    rw, ref, dem = params.reward, params.reference, params.terrain
    e = pe * M_PER_FT + params.origin_east_m
    n = pn * M_PER_FT + params.origin_north_m
    alt = h * M_PER_FT
    nref = ref.east_m.shape[0]
    f = t / ref.dt_s
    k = int(math.floor(f))
    if k >= nref - 1:
        k, w = nref - 2, 1.0
    elif k < 0:
        k, w = 0, 0.0
    else:
        w = f - k
    re = _lerp(ref.east_m, k, w)
    rn = _lerp(ref.north_m, k, w)
    ra = _lerp(ref.alt_m, k, w)
    dv = alt - ra
    c = ((e - re) ** 2 + (n - rn) ** 2) / rw.horizontal_scale_m ** 2 + (dv / rw.vertical_scale_m) ** 2
    c += _hinge(-dv - rw.below_ref_limit_m, rw.below_ref_scale_m)
    ground = bilinear_elevation(dem.z_m, dem.x0_m, dem.y0_m, dem.dx_m, dem.dy_m, e, n)
    if ground != ground:
        return c + rw.off_dem_penalty
    return c + _hinge(rw.min_clearance_m - (alt - ground), rw.clearance_scale_m)


@kernel
def _same_vector(a, b):
    """Whether the 1-D arrays ``a`` and ``b`` (of one length) are equal element by element."""
    for j in range(a.shape[0]):
        if a[j] != b[j]:
            return False
    return True


@kernel
def _leading_agreement(a, b):
    """The number of leading rows on which the (N, nu) controls ``a`` and ``b`` agree.  (Element
    by element: a row view per row, each with its reference count, cost more than the
    comparisons, in the planner's most frequent call.)"""
    for n in range(a.shape[0]):
        for j in range(a.shape[1]):
            if a[n, j] != b[n, j]:
                return n
    return a.shape[0]


@kernel
def _memo_lookup(xn, u, memo, reuse_prefix):
    """``(slot, prefix)``: the memo slot of shared states ``xn`` whose control agrees with ``u`` on
    the longest run of leading intervals, and that run's length (N: the whole rollout is there;
    0 and slot -1: nothing to reuse).  Without ``reuse_prefix`` only a whole match counts."""
    n = u.shape[0]
    if n != memo.u.shape[1]:
        return -1, 0
    best, best_len = -1, 0
    for s in range(MEMO_SLOTS):
        if memo.last_use[s] < 0:
            continue
        if not _same_vector(memo.key[s], xn):
            continue
        length = _leading_agreement(memo.u[s], u)
        if length == n:
            memo.clock[0] += 1
            memo.last_use[s] = memo.clock[0]
            return s, n
        if reuse_prefix and length > best_len:
            best, best_len = s, length
    return best, best_len


@kernel
def _memo_store(xn, u, states, positions, penalty, shared, memo):
    """Store a nominal rollout in the least recently used memo slot."""
    n = u.shape[0]
    if n != memo.u.shape[1]:
        return
    o = 0
    for s in range(1, MEMO_SLOTS):
        if memo.last_use[s] < memo.last_use[o]:
            o = s
    memo.clock[0] += 1
    memo.last_use[o] = memo.clock[0]
    memo.shared[o] = shared
    memo.u[o] = u
    memo.key[o] = xn
    memo.states[o] = states
    memo.positions[o] = positions
    memo.penalty[o] = penalty


# ----------------------------------------------------------------------------- anticipation
#: how long the planner's thread waits for a helper's rollout before computing it itself (spin
#: iterations, a few ms: a helper descheduled by the system never stalls the planner)
SPIN_LIMIT = 200_000


@kernel
def _memo_find(xn, u, memo):
    """The memo slot holding the whole rollout of shared states ``xn`` under ``u``, or -1 (the
    memo's use clock is left as it is)."""
    for s in range(MEMO_SLOTS):
        if memo.last_use[s] >= 0 and _same_vector(memo.key[s], xn) and \
                _leading_agreement(memo.u[s], u) == u.shape[0]:
            return s
    return -1


@kernel
def _find_task(a, xn, u):
    """The slot of the live task (not EMPTY or cancelled) for shared states ``xn`` and control
    ``u``, or -1.  Publisher only."""
    board = a.board
    for t in range(board.status.shape[0]):
        status = taskboard.status_of(board, t)
        if status == taskboard.EMPTY or status == taskboard.CANCEL:
            continue
        if _same_vector(a.key[t], xn) and _leading_agreement(a.control[t], u) == u.shape[0]:
            return t
    return -1


#: how :func:`_advance` ended
COMPLETED, PAUSED, ABANDONED = 0, 1, 2


@kernel
def _advance(t, params, a, claimant, awaited):
    """Compute task ``t`` of the :class:`Anticipated` ``a`` from its ``progress`` on: intervals of
    the nominal rollout of ``key[t]`` under ``control[t]`` (:func:`rollout_intervals`, the same
    numbers as one :func:`rollout`), then the shared penalty of :func:`tf_log_reward`.  Between
    intervals a helper stops if the task was withdrawn (ABANDONED) and the planner's thread, when
    it computes ahead while waiting for task ``awaited``, stops once that one is no longer being
    computed (PAUSED: the progress is kept).  Returns COMPLETED, PAUSED or ABANDONED."""
    board = a.board
    u = a.control[t]
    n = u.shape[0]
    surf = np.empty(N_SURFACES)
    v0 = np.zeros((n, 3))
    for i in range(a.progress[t], n):
        if claimant == HELPER and taskboard.cancelled(board, t):
            return ABANDONED
        if awaited >= 0 and taskboard.status_of(board, awaited) != HELPER:
            return PAUSED
        rollout_intervals(a.key[t], v0, False, u, params.rollout, a.states[t], a.nz[t], surf,
                          a.positions[t], i, i + 1)
        a.progress[t] = i + 1
    a.shared[t] = shared_penalty(a.states[t], a.nz[t], params.reward, a.penalty[t], a.prefix[t])
    return COMPLETED


@kernel
def _take_anticipated(xn, u, params, a):
    """Planner's thread, on a memo miss: the slot of the :class:`Anticipated` ``a`` holding the
    finished rollout of ``(xn, u)``, or -1 (not anticipated: compute it as usual).  An open task
    is computed here; while a helper computes it, the planner's thread works on the next open
    task (an iteration further on) and pauses that as soon as the helper is done."""
    board = a.board
    t = _find_task(a, xn, u)
    if t < 0:
        return -1
    spins = 0
    while True:
        status = taskboard.status_of(board, t)
        if status == taskboard.DONE:
            return t
        if status == taskboard.OPEN:
            if taskboard.claim(board, t, MAIN):
                _advance(t, params, a, MAIN, -1)
                taskboard.finish(board, t, MAIN)
                return t
        elif status == HELPER:
            other = taskboard.claim_next(board, MAIN)
            if other >= 0:
                if _advance(other, params, a, MAIN, t) == COMPLETED:
                    taskboard.finish(board, other, MAIN)
                else:
                    taskboard.release(board, other, MAIN, True)
            else:
                spins += 1
                if spins > SPIN_LIMIT:
                    return -1
        else:
            return -1


@kernel
def tf_anticipate(x0, v, u, guesses, n_guesses, bound, params, memo):
    """The :class:`~ppc_flight.core.model.Anticipation` kernel: the chain rests at ``u`` (N, 4)
    with replicates ``x0`` (B, NX_TF), ``v``; ``guesses[:n_guesses]`` (G, N, 4) are the controls
    it most likely evaluates next, the first one now (structure path).  Withdraws every
    task no guess asks for, then posts the nominal rollouts of the later guesses that are not on
    the board yet, each starting from the rest's rollout (in the memo) over the leading intervals
    where its control agrees with ``u``.  Keeps ``bound`` (an
    :class:`~ppc_flight.core.same_kernels.AcceptanceBound`) for the evaluation of ``guesses[0]``
    that follows (:func:`tf_log_reward` may stop it early)."""
    if not params.rollout.structure or x0.shape[0] == 0:
        return
    a = memo.anticipated
    pending = a.bound[0]
    pending.active = True
    pending.beta = bound.beta
    pending.log_u = bound.log_u
    pending.lr_sum = bound.lr_sum
    board = a.board
    xn = _shared_states(x0[0])
    n = u.shape[0]
    for t in range(board.status.shape[0]):
        status = taskboard.status_of(board, t)
        if status == taskboard.EMPTY or status == taskboard.CANCEL:
            continue
        wanted = _same_vector(a.key[t], xn)
        if wanted:
            wanted = False
            for k in range(n_guesses):
                if _leading_agreement(a.control[t], guesses[k]) == n:
                    wanted = True
                    break
        if not wanted:
            taskboard.withdraw(board, t)
    if n_guesses < 2:
        return
    rest = _memo_find(xn, u, memo)
    if rest < 0:
        return
    for k in range(1, n_guesses):
        if _find_task(a, xn, guesses[k]) >= 0:
            continue
        t = taskboard.empty_slot(board)
        if t < 0:
            return
        a.key[t] = xn
        a.control[t] = guesses[k]
        prefix = _leading_agreement(guesses[k], u) if params.rollout.reuse_prefix else 0
        for i in range(prefix):
            a.states[t, i] = memo.states[rest, i]
            a.positions[t, i] = memo.positions[rest, i]
            a.penalty[t, i] = memo.penalty[rest, i]
        a.prefix[t] = prefix
        a.progress[t] = prefix
        taskboard.publish(board, t)


@kernel(nogil=True)
def tf_helper(params, memo):
    """A helper thread's loop (:class:`~ppc_flight.core.model.Anticipation`): compute open tasks,
    earliest first, until the board's stop flag is set."""
    a = memo.anticipated
    board = a.board
    while not taskboard.stop_requested(board):
        t = taskboard.claim_next(board, HELPER)
        if t >= 0:
            if _advance(t, params, a, HELPER, -1) == COMPLETED:
                taskboard.finish(board, t, HELPER)
            else:
                taskboard.release(board, t, HELPER, False)


def _board_of(memo: RolloutMemo) -> TaskBoard:
    return memo.anticipated.board


@kernel
def _replicate_offsets(x0, xn):
    """``(B, 3)``: each replicate's navigation states ``x0[:, NAV]`` relative to the nominal
    rollout's start ``xn`` (pn, pe, h - h_atm), the running offsets of :func:`_position_costs`."""
    offset = np.empty((x0.shape[0], 3))
    for b in range(x0.shape[0]):
        offset[b, 0] = x0[b, sl.PN]
        offset[b, 1] = x0[b, sl.PE]
        offset[b, 2] = x0[b, sl.H] - xn[sl.H]
    return offset


@kernel
def _position_costs(x0, v, states, params, start, stop, offset, costs):
    """:func:`position_penalty` of every replicate ``b`` at instants ``start .. stop - 1`` into
    ``costs[b, i]`` (B, N): replicate ``b`` is at the nominal ``states[i]`` plus ``offset[b]``
    (B, 3), to which its disturbances ``v[b, i]`` are added instant by instant (updated)."""
    dtc = params.rollout.dt_s * params.rollout.steps
    for i in range(start, stop):
        for b in range(x0.shape[0]):
            offset[b, 0] += v[b, i, 0]
            offset[b, 1] += v[b, i, 1]
            offset[b, 2] += v[b, i, 2]
            costs[b, i] = position_penalty(states[i, sl.PN] + offset[b, 0],
                                           states[i, sl.PE] + offset[b, 1],
                                           states[i, sl.H] + offset[b, 2],
                                           x0[b, T_S] + dtc * (i + 1), params)


@kernel
def _replicate_log_rewards(shared, costs, count, out):
    """``out[b] = -(shared + costs[b, 0] + ... + costs[b, count - 1])``, summed in that order."""
    for b in range(costs.shape[0]):
        c = shared
        for i in range(count):
            c += costs[b, i]
        out[b] = -c


#: the last intervals of a bounded rollout (:func:`_rollout_unless_rejected`) are computed one at
#: a time, each followed by the rejection test; the ones before in one call (the test rarely
#: stops a rollout that early, measured: at instant 13 of 16 on average)
BOUNDED_TAIL = 6


@kernel
def _rollout_unless_rejected(xn, x0, v, u, params, states, nz, positions, penalty, prefix, bound,
                             costs):
    """The structure path's nominal rollout of shared states ``xn`` under ``u`` from interval
    ``prefix`` on (``states``, ``positions``, ``penalty`` hold the earlier ones) with the
    per-instant position terms of the replicates ``x0`` (B, NX_TF), ``v`` (B, N, 3) into ``costs``
    (B, N), stopped as soon as the :class:`~ppc_flight.core.same_kernels.AcceptanceBound`
    ``bound`` rejects the move whatever the remaining instants add (every term is a non-negative
    cost, so the log-rewards so far are upper bounds: :func:`rejected_by`).  Returns False if
    stopped; True with ``penalty`` complete and the position terms in ``costs``, computed by the
    same operations in the same order (the same numbers)."""
    n = u.shape[0]
    ro, rw = params.rollout, params.reward
    surf = np.empty(N_SURFACES)
    offset = _replicate_offsets(x0, xn)
    upper = np.empty(x0.shape[0])
    _position_costs(x0, v, states, params, 0, prefix, offset, costs)
    shared = 0.0     # the partial sum of penalty[:done], in shared_penalty's order
    for j in range(prefix):
        shared += penalty[j]
    done = prefix
    while done < n:
        end = max(prefix + 1, n - BOUNDED_TAIL) if done == prefix else done + 1
        rollout_intervals(xn, v[0], False, u, ro, states, nz, surf, positions, done, end)
        _position_costs(x0, v, states, params, done, end, offset, costs)
        for j in range(done, end):
            penalty[j] = state_penalty(states[j], nz[j], rw)
            shared += penalty[j]
        done = end
        if done < n:
            _replicate_log_rewards(shared, costs, done, upper)
            if rejected_by(bound, upper):
                return False
    return True


@kernel
def tf_log_reward(x0, v, u, params, memo, out):
    """``out[b] = log r((x0[b], v[b]), u)``: ``x0`` (B, NX_TF), ``v`` (B, N, 3), ``u`` (N, 4),
    ``params`` a :class:`TFParams`, ``memo`` a :class:`RolloutMemo` (structure path)."""
    nb = x0.shape[0]
    if nb == 0:
        return
    n = u.shape[0]
    ro, rw = params.rollout, params.reward
    dtc = ro.dt_s * ro.steps
    states = np.empty((n, NX_SL))
    positions = np.empty((n, sl.NU))
    nz = np.empty(n)
    surf = np.empty(N_SURFACES)
    if ro.structure:
        xn = _shared_states(x0[0])
        a = memo.anticipated
        pending = a.bound[0]
        bounded = pending.active
        pending.active = False
        costs = np.empty((nb, n))
        costs_done = False
        s, prefix = _memo_lookup(xn, u, memo, ro.reuse_prefix)
        if prefix == n:
            states[:] = memo.states[s]
            shared = memo.shared[s]
        else:
            penalty = np.empty(n)
            t = _take_anticipated(xn, u, params, a)
            if t >= 0:
                states[:] = a.states[t]
                positions[:] = a.positions[t]
                penalty[:] = a.penalty[t]
                shared = a.shared[t]
            else:
                if prefix > 0:
                    states[:prefix] = memo.states[s, :prefix]
                    positions[:prefix] = memo.positions[s, :prefix]
                    penalty[:prefix] = memo.penalty[s, :prefix]
                if bounded:
                    bound = AcceptanceBound(pending.beta, pending.log_u, pending.lr_sum)
                    if not _rollout_unless_rejected(xn, x0, v, u, params, states, nz, positions,
                                                    penalty, prefix, bound, costs):
                        out[:] = -np.inf
                        return
                    costs_done = True    # and every penalty: shared_penalty only sums them
                else:
                    rollout(xn, v[0], False, u, ro, states, nz, surf, positions, prefix)
                shared = shared_penalty(states, nz, rw, penalty, n if costs_done else prefix)
            _memo_store(xn, u, states, positions, penalty, shared, memo)
        if not costs_done:
            _position_costs(x0, v, states, params, 0, n, _replicate_offsets(x0, xn), costs)
        _replicate_log_rewards(shared, costs, n, out)
    else:
        for b in range(nb):
            rollout(x0[b], v[b], True, u, ro, states, nz, surf, positions, 0)
            c = 0.0
            for i in range(n):
                c += state_penalty(states[i], nz[i], rw)
                c += position_penalty(states[i, sl.PN], states[i, sl.PE], states[i, sl.H],
                                      x0[b, T_S] + dtc * (i + 1), params)
            out[b] = -c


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
        xn = _shared_states(x[0])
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


class TerrainFollowingProblem:
    """The :class:`~ppc_flight.core.model.HorizonProblem` of F-16 terrain following; picklable.

    ``TerrainFollowingProblem(config, params)`` with ``params`` from :func:`pack_params` (see
    :func:`ppc_flight.terrain_following.flight.build_problem` for building it from a terrain and a reference).
    """

    nx = NX_TF
    nu = sl.NU
    nv = 3
    kernel = staticmethod(tf_log_reward)

    def __init__(self, config: TFConfig, params: TFParams):
        self.config = config
        self.params = params
        self.horizon = config.model.horizon
        self.u_low = sl.U_MIN.copy()
        self.u_high = sl.U_MAX.copy()
        self._sd_ft = math.sqrt(config.model.position_noise_var_ft2)

    def new_memo(self) -> RolloutMemo:
        """An empty memo for the kernel (each evaluator and pool worker owns one)."""
        return new_memo(self.horizon)

    def anticipation(self) -> Anticipation | None:
        """Helper threads compute the nominal rollouts of the chain's next proposals (structure
        path; module docstring); None on the general path (every replicate its own rollout)."""
        if not self.params.rollout.structure:
            return None
        return Anticipation(kernel=tf_anticipate, helper=tf_helper, board=_board_of,
                            depth=TASKS)

    def sample_disturbances(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, N, 3)`` position perturbations (north, east, up, ft)."""
        return self._sd_ft * rng.standard_normal((n, self.horizon, 3))

    def predict(self, x: np.ndarray, u: np.ndarray, per_row: bool = False) -> np.ndarray:
        """Deterministic one-interval transition of ``x`` (B, NX_TF) under ``u`` (4,);
        ``per_row`` as in :func:`predict_batch`."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        out = np.empty_like(x)
        predict_batch(x, np.ascontiguousarray(u, dtype=np.float64), self.params, per_row, out)
        return out

    def reference_at(self, t_s: float) -> np.ndarray:
        """The reference (east, north, alt m) at time ``t_s`` as the kernel sees it, (3,)."""
        ref = self.params.reference
        grid = np.arange(ref.east_m.size) * ref.dt_s
        return np.array([np.interp(t_s, grid, a) for a in (ref.east_m, ref.north_m, ref.alt_m)])
