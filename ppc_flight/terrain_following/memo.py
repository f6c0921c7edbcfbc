"""The structure path's memo: the last nominal rollouts, reused exactly (paper Section 5.2.1).

Within one SAME iteration the state sampler evaluates its proposals under the current ``u`` and the
control sampler the current replicates under a proposed ``u'``; the current ``u`` is always one of
the last two controls evaluated.  The kernel therefore keeps the nominal rollouts of the last
:data:`MEMO_SLOTS` = 2 (shared states, ``u``) pairs in its :class:`RolloutMemo` (owned by the
evaluator: ``problem.new_memo()``; ``params`` is never written) and reuses one when both are equal,
so an iteration costs one rollout, not two.  **Prefix reuse** (``model.reuse_prefix``): a block
proposal changes the controls only from its first perturbed interval on, so the memo also keeps
each rollout's actuator positions and per-instant state penalties, and a rollout under ``u'``
continues from the stored state at the end of the longest run of leading intervals where ``u'``
agrees with a stored control (:func:`memo_lookup`): on average about half of a rollout.  A hit
returns exactly the numbers a recomputation would (tested), so the memo never changes a result; a
pool worker keeps its own.  The memo also holds the rollouts the helper threads compute ahead
(:class:`Anticipated`, :mod:`ppc_flight.terrain_following.anticipation`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.core.taskboard import TASKS, TaskBoard, new_board
from ppc_flight.terrain_following.state import NX_SL, NX_TF
from ppc_flight.util.jit import kernel

#: nominal rollouts the memo keeps
MEMO_SLOTS = 2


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


@kernel
def same_vector(a, b):
    """Whether the 1-D arrays ``a`` and ``b`` (of one length) are equal element by element."""
    for j in range(a.shape[0]):
        if a[j] != b[j]:
            return False
    return True


@kernel
def leading_agreement(a, b):
    """The number of leading rows on which the (N, nu) controls ``a`` and ``b`` agree.  (Element
    by element: a row view per row, each with its reference count, cost more than the
    comparisons, in the planner's most frequent call.)"""
    for n in range(a.shape[0]):
        for j in range(a.shape[1]):
            if a[n, j] != b[n, j]:
                return n
    return a.shape[0]


@kernel
def memo_lookup(xn, u, memo, reuse_prefix):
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
        if not same_vector(memo.key[s], xn):
            continue
        length = leading_agreement(memo.u[s], u)
        if length == n:
            memo.clock[0] += 1
            memo.last_use[s] = memo.clock[0]
            return s, n
        if reuse_prefix and length > best_len:
            best, best_len = s, length
    return best, best_len


@kernel
def memo_store(xn, u, states, positions, penalty, shared, memo):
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


@kernel
def memo_find(xn, u, memo):
    """The memo slot holding the whole rollout of shared states ``xn`` under ``u``, or -1 (the
    memo's use clock is left as it is)."""
    for s in range(MEMO_SLOTS):
        if memo.last_use[s] >= 0 and same_vector(memo.key[s], xn) and \
                leading_agreement(memo.u[s], u) == u.shape[0]:
            return s
    return -1
