"""Helper threads that compute the structure path's next nominal rollouts ahead of the planner
(:class:`~ppc_flight.core.model.Anticipation`; paper Section 5.2.1's rollouts on a second core).

The controls of the chain's coming iterations are known for each outcome of the moves before them
(the proposals of the pre-drawn increments); the planner guesses the likely outcomes (a block move
that starts late in the horizon is mostly accepted, one that starts early mostly rejected:
:func:`~ppc_flight.core.same_kernels._guess_next`).  :func:`tf_anticipate` posts the nominal
rollouts of the next guesses as tasks on the memo's :class:`~ppc_flight.core.taskboard.TaskBoard`
(each with its inputs and the rest's rollout over the leading intervals it shares); helper threads
(:func:`tf_helper`) compute them earliest first, interval by interval, and give up a task as soon as
a move that ended otherwise than guessed makes it moot.  On a miss, the log-reward kernel
(:func:`take_anticipated`) takes a finished task, computes an open one itself, or, while a helper
is on it, works on the next open task and pauses that (to be resumed by any thread) the moment the
helper is done.  Each task is computed by the same operations as the planner's own rollout, so a
plan is bit-identical with any number of helpers (tested).  Its tasks live in the memo
(:class:`~ppc_flight.terrain_following.memo.Anticipated`); the board's status words are the only
thing the threads share without a lock (:mod:`ppc_flight.core.taskboard`).
"""

from __future__ import annotations

import numpy as np

from ppc_flight.core import taskboard
from ppc_flight.core.taskboard import HELPER, MAIN, TaskBoard
from ppc_flight.terrain_following.memo import (RolloutMemo, leading_agreement, memo_find,
                                               same_vector)
from ppc_flight.terrain_following.reward import shared_penalty
from ppc_flight.terrain_following.rollout import rollout_intervals, shared_states
from ppc_flight.terrain_following.state import N_SURFACES
from ppc_flight.util.jit import kernel

#: how long the planner's thread waits for a helper's rollout before computing it itself (spin
#: iterations, a few ms: a helper descheduled by the system never stalls the planner)
SPIN_LIMIT = 200_000


@kernel
def find_task(a, xn, u):
    """The slot of the live task (not EMPTY or cancelled) for shared states ``xn`` and control
    ``u``, or -1.  Publisher only."""
    board = a.board
    for t in range(board.status.shape[0]):
        status = taskboard.status_of(board, t)
        if status == taskboard.EMPTY or status == taskboard.CANCEL:
            continue
        if same_vector(a.key[t], xn) and leading_agreement(a.control[t], u) == u.shape[0]:
            return t
    return -1


#: how :func:`advance_task` ended
COMPLETED, PAUSED, ABANDONED = 0, 1, 2


@kernel
def advance_task(t, params, a, claimant, awaited):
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
def take_anticipated(xn, u, params, a):
    """Planner's thread, on a memo miss: the slot of the :class:`Anticipated` ``a`` holding the
    finished rollout of ``(xn, u)``, or -1 (not anticipated: compute it as usual).  An open task
    is computed here; while a helper computes it, the planner's thread works on the next open
    task (an iteration further on) and pauses that as soon as the helper is done."""
    board = a.board
    t = find_task(a, xn, u)
    if t < 0:
        return -1
    spins = 0
    while True:
        status = taskboard.status_of(board, t)
        if status == taskboard.DONE:
            return t
        if status == taskboard.OPEN:
            if taskboard.claim(board, t, MAIN):
                advance_task(t, params, a, MAIN, -1)
                taskboard.finish(board, t, MAIN)
                return t
        elif status == HELPER:
            other = taskboard.claim_next(board, MAIN)
            if other >= 0:
                if advance_task(other, params, a, MAIN, t) == COMPLETED:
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
    xn = shared_states(x0[0])
    n = u.shape[0]
    for t in range(board.status.shape[0]):
        status = taskboard.status_of(board, t)
        if status == taskboard.EMPTY or status == taskboard.CANCEL:
            continue
        wanted = same_vector(a.key[t], xn)
        if wanted:
            wanted = False
            for k in range(n_guesses):
                if leading_agreement(a.control[t], guesses[k]) == n:
                    wanted = True
                    break
        if not wanted:
            taskboard.withdraw(board, t)
    if n_guesses < 2:
        return
    rest = memo_find(xn, u, memo)
    if rest < 0:
        return
    for k in range(1, n_guesses):
        if find_task(a, xn, guesses[k]) >= 0:
            continue
        t = taskboard.empty_slot(board)
        if t < 0:
            return
        a.key[t] = xn
        a.control[t] = guesses[k]
        prefix = leading_agreement(guesses[k], u) if params.rollout.reuse_prefix else 0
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
            if advance_task(t, params, a, HELPER, -1) == COMPLETED:
                taskboard.finish(board, t, HELPER)
            else:
                taskboard.release(board, t, HELPER, False)


def board_of(memo: RolloutMemo) -> TaskBoard:
    return memo.anticipated.board
