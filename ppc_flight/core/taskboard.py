"""A lock-free board of anticipated control evaluations, shared by the planner's thread and helper
threads (the second core).

The controls the SAME chain evaluates next are known in advance for each outcome of the moves
before them (every random increment is pre-drawn, :class:`~ppc_flight.core.same_kernels.Draws`):
the proposals of the coming iterations from the control the chain will hold then, the most likely
outcome of each move taken (:func:`~ppc_flight.core.same_kernels._guess_next`), valid until a move
ends otherwise.
:func:`~ppc_flight.core.same_kernels.run_block` hands them to the problem's ``anticipate`` kernel
(:class:`~ppc_flight.core.model.Anticipation`), which posts them here as *tasks*; helper threads
(``nogil`` kernels started by :class:`~ppc_flight.core.evaluators.InProcessEvaluator`) claim and
compute them, and the planner's thread takes a finished task instead of computing that control
itself.  What a task computes, and where its inputs and results live, is the problem's (the
F-16's nominal rollout, exactly the numbers the planner would have computed), so anticipation
changes no result: only which thread computes it.

Every slot has a status (:data:`EMPTY` ``OPEN`` ``HELPER`` ``MAIN`` ``DONE`` ``CANCEL``),
changed only with the atomics of :mod:`ppc_flight.util.atomics`:

* the planner's thread (the only publisher) writes a task's inputs into an EMPTY slot, then
  publishes it ``-> OPEN`` (release);
* a claimant takes it ``OPEN -> HELPER`` or ``OPEN -> MAIN`` (compare-and-swap, acquire) and owns
  the slot until it ends ``-> DONE`` (the results then belong to the planner's thread), ``-> OPEN``
  (paused, to be resumed by any claimant) or, when cancelled, ``-> EMPTY``;
* the planner's thread withdraws a task it no longer wants without waiting: ``OPEN`` or ``DONE ->
  EMPTY``, a helper's ``HELPER -> CANCEL`` (the helper empties the slot at its next check).

``flags`` ``(3,)`` int64: ``STOP`` (helpers return when set) and ``NEXT_ORDER`` (the publisher's
counter: claimants take the open task with the lowest ``order``, the earliest iteration).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ppc_flight.util.atomics import atomic_cas, atomic_load, atomic_store
from ppc_flight.util.jit import kernel

EMPTY, OPEN, HELPER, MAIN, DONE, CANCEL = -1, 0, 1, 2, 3, 4
STOP, NEXT_ORDER = 0, 1
#: task slots per board: the chain's likely next proposals, and one a helper may still be
#: letting go of
TASKS = 4


class TaskBoard(NamedTuple):
    """``flags`` ``(2,)`` (module docstring), ``status`` ``(T,)`` and ``order`` ``(T,)`` int64."""

    flags: np.ndarray
    status: np.ndarray
    order: np.ndarray


def new_board(tasks: int = TASKS) -> TaskBoard:
    """An empty board of ``tasks`` slots."""
    return TaskBoard(flags=np.zeros(2, dtype=np.int64), status=np.full(tasks, EMPTY, dtype=np.int64),
                     order=np.zeros(tasks, dtype=np.int64))


@kernel
def status_of(board, t):
    """The status of slot ``t`` (acquire)."""
    return atomic_load(board.status, t)


@kernel
def withdraw(board, t):
    """Publisher: give up task ``t`` without waiting (module docstring)."""
    while True:
        s = atomic_load(board.status, t)
        if s == EMPTY or s == CANCEL:
            return
        if s == DONE or s == MAIN:
            atomic_store(board.status, t, EMPTY)
            return
        if s == OPEN and atomic_cas(board.status, t, OPEN, EMPTY):
            return
        if s == HELPER and atomic_cas(board.status, t, HELPER, CANCEL):
            return


@kernel
def empty_slot(board):
    """Publisher: an EMPTY slot, or -1."""
    for t in range(board.status.shape[0]):
        if atomic_load(board.status, t) == EMPTY:
            return t
    return -1


@kernel
def publish(board, t):
    """Publisher: open task ``t`` (its inputs written), later than every task before it."""
    board.flags[NEXT_ORDER] += 1
    board.order[t] = board.flags[NEXT_ORDER]
    atomic_store(board.status, t, OPEN)


@kernel
def claim(board, t, claimant):
    """Take open task ``t`` for ``claimant`` (HELPER or MAIN); False if it is not open."""
    return atomic_cas(board.status, t, OPEN, claimant)


@kernel
def claim_next(board, claimant):
    """Take the open task of the earliest iteration for ``claimant``: its slot, or -1 when none
    is open."""
    status = board.status
    while True:
        best = -1
        for t in range(status.shape[0]):
            if atomic_load(status, t) == OPEN and (best < 0 or board.order[t] < board.order[best]):
                best = t
        if best < 0:
            return -1
        if atomic_cas(status, best, OPEN, claimant):
            return best


@kernel
def cancelled(board, t):
    """Helper: whether the publisher withdrew task ``t``."""
    return atomic_load(board.status, t) == CANCEL


@kernel
def finish(board, t, claimant):
    """A claimant's task ``t`` is complete: DONE, or EMPTY if it was withdrawn meanwhile."""
    if not atomic_cas(board.status, t, claimant, DONE):
        atomic_store(board.status, t, EMPTY)


@kernel
def release(board, t, claimant, completed_part):
    """A claimant stops working on ``t`` before its end: paused (``completed_part``: OPEN again,
    its progress kept for whoever claims it next) or abandoned after a cancellation (EMPTY)."""
    if not (completed_part and atomic_cas(board.status, t, claimant, OPEN)):
        atomic_store(board.status, t, EMPTY)


@kernel
def stop_requested(board):
    """Helper: whether helpers should return."""
    return atomic_load(board.flags, STOP) != 0


@kernel
def set_stop(board, stop):
    """Ask helpers to return (``stop`` True) or let them run (False)."""
    atomic_store(board.flags, STOP, 1 if stop else 0)
