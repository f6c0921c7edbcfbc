"""F-16 terrain following as a PPC horizon problem (paper Section 5.2.1).

The modules of the problem, one concept each: :mod:`~ppc_flight.terrain_following.state` (the
state's named fields), :mod:`~ppc_flight.terrain_following.params` (the kernels' numbers),
:mod:`~ppc_flight.terrain_following.rollout` (the prediction model),
:mod:`~ppc_flight.terrain_following.reward` (the per-instant reward),
:mod:`~ppc_flight.terrain_following.memo` (the rollouts kept between calls) and
:mod:`~ppc_flight.terrain_following.anticipation` (the helper threads); this one holds the
log-reward kernel that puts them together and the :class:`TerrainFollowingProblem`.

**State** ``x`` ``(NX_TF,)``: :mod:`~ppc_flight.terrain_following.state`.  The mismatch parameters
are unknown: the filter estimates them (:mod:`~ppc_flight.terrain_following.filter`), and the
replicates take them from its posterior, each its own on the general path, the posterior mean on
the structure path, so that every row of a structure batch shares every state but the navigation
states (the filter and its samplers build them so).  **Disturbances** ``v`` ``(N, 3)``: position
perturbations (north, east, up, ft) ~ N(0, position_noise_var_ft2) added at the control instants
``t_k + 0.32 i``, ``i = 1..N``.  **Controls** ``u`` ``(N, 4)`` = [throttle 0-1, elevator,
aileron, rudder deg] (sample-and-hold, Stevens-Lewis limits), commands to the same first-order
rate-limited actuators the plant uses.

**Two replicate evaluations** (``model.replicates``):

* ``general``: one rollout per replicate; the noise is added to that rollout at each instant, and
  the atmosphere (density, Mach, thrust tables) is evaluated at the replicate's own altitude.
* ``structure``: with only positions perturbed and a flat earth, the derivative depends on
  position only through the altitude of the atmosphere.  One *nominal* rollout from the shared
  states (starting at altitude ``x[H_ATM]``, no noise) serves every replicate of the call; replicate
  ``b`` is at ``pos_b(i) = pos_b(0) + (pos_nom(i) - pos_nom(0)) + sum_{j<=i} v_b(j)``.  The
  approximation: the atmosphere is the nominal altitude's, not the replicate's.  Replicates differ
  by a few ft in altitude (filter spread ~2 ft, noise ~4 ft after 16 instants), where the density
  changes by ~1e-4 relative; measured in ``experiments/bench_f16_planner.py``.  The nominal
  rollouts are kept in the memo (:mod:`~ppc_flight.terrain_following.memo`) and computed ahead by
  helper threads (:mod:`~ppc_flight.terrain_following.anticipation`).

With ``model.atmosphere = "frozen"`` both use the atmosphere at ``x[H_ATM]`` for the whole horizon,
and then they agree to round-off (tested).

**Early rejection**: every reward term is a non-negative cost, so the log-rewards of a rollout
only fall as it goes on.  With the helpers, the planner's own rollout of the proposal about to be
decided (:func:`_rollout_unless_rejected`) checks after each of its last intervals whether the
move is already rejected whatever the remaining instants add
(:func:`~ppc_flight.core.same_kernels.rejected_by`, with the move's uniform and the current
log-rewards from :func:`~ppc_flight.terrain_following.anticipation.tf_anticipate`) and then stops,
returning -inf: the same decision, so the same chain (tested); on the bench's later horizon about
5 % of the planning time.
"""

from __future__ import annotations

import math

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.core.model import Anticipation, StagewiseModel
from ppc_flight.core.same_kernels import AcceptanceBound, rejected_by
from ppc_flight.core.taskboard import TASKS
from ppc_flight.terrain_following.anticipation import (board_of, take_anticipated, tf_anticipate,
                                                       tf_helper)
from ppc_flight.terrain_following.config import TFConfig
from ppc_flight.terrain_following.memo import RolloutMemo, memo_lookup, memo_store, new_memo
from ppc_flight.terrain_following.params import TFParams
from ppc_flight.terrain_following.reward import (position_costs, position_penalty,
                                                 replicate_log_rewards, replicate_offsets,
                                                 shared_penalty, state_penalty)
from ppc_flight.terrain_following.rollout import (predict_batch, rollout, rollout_intervals,
                                                  shared_states)
from ppc_flight.terrain_following.stages import stagewise_model
from ppc_flight.terrain_following.state import N_SURFACES, NX_SL, NX_TF, T_S
from ppc_flight.util.jit import kernel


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
    offset = replicate_offsets(x0, xn)
    upper = np.empty(x0.shape[0])
    position_costs(x0, v, states, params, 0, prefix, offset, costs)
    shared = 0.0     # the partial sum of penalty[:done], in shared_penalty's order
    for j in range(prefix):
        shared += penalty[j]
    done = prefix
    while done < n:
        end = max(prefix + 1, n - BOUNDED_TAIL) if done == prefix else done + 1
        rollout_intervals(xn, v[0], False, u, ro, states, nz, surf, positions, done, end)
        position_costs(x0, v, states, params, done, end, offset, costs)
        for j in range(done, end):
            penalty[j] = state_penalty(states[j], nz[j], rw)
            shared += penalty[j]
        done = end
        if done < n:
            replicate_log_rewards(shared, costs, done, upper)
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
        xn = shared_states(x0[0])
        a = memo.anticipated
        pending = a.bound[0]
        bounded = pending.active
        pending.active = False
        costs = np.empty((nb, n))
        costs_done = False
        s, prefix = memo_lookup(xn, u, memo, ro.reuse_prefix)
        if prefix == n:
            states[:] = memo.states[s]
            shared = memo.shared[s]
        else:
            penalty = np.empty(n)
            t = take_anticipated(xn, u, params, a)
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
            memo_store(xn, u, states, positions, penalty, shared, memo)
        if not costs_done:
            position_costs(x0, v, states, params, 0, n, replicate_offsets(x0, xn), costs)
        replicate_log_rewards(shared, costs, n, out)
    else:
        for b in range(nb):
            rollout(x0[b], v[b], True, u, ro, states, nz, surf, positions, 0)
            c = 0.0
            for i in range(n):
                c += state_penalty(states[i], nz[i], rw)
                c += position_penalty(states[i, sl.PN], states[i, sl.PE], states[i, sl.H],
                                      x0[b, T_S] + dtc * (i + 1), params)
            out[b] = -c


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
        self.horizon = config.planner.horizon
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
        return Anticipation(kernel=tf_anticipate, helper=tf_helper, board=board_of,
                            depth=TASKS)

    def stagewise(self) -> StagewiseModel:
        """The horizon one interval at a time with the reward as residuals, for iLQR
        (:mod:`~ppc_flight.terrain_following.stages`)."""
        return stagewise_model(self.params)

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
