"""The batched model contract of PPC (paper Section 2-3; DESIGN section 3).

A problem plugs into the core by providing two small objects, never one particle at a time:

* a :class:`StateSpaceModel` -- the controlled hidden-Markov model (1)-(2): the prior ``p(x_0)``,
  the transition ``p(x_k | x_{k-1}, u_{k-1})`` (3) and the observation likelihood ``p(y_k | x_k)``
  (5), all over a leading batch axis ``(B, nx)``;
* a :class:`HorizonProblem` -- what the SAME planner needs for one planning horizon of N control
  intervals: the disturbance prior ``p(v)`` (11), the control box, and the horizon log-reward
  ``log r(c, u)`` of replicates ``c = (x_k, v)`` under one control trajectory ``u`` (10).

The log-reward is supplied as a numba ``@njit`` kernel with the fixed signature ::

    kernel(x0 (B, nx) float64, v (B, N, nv) float64, u (N, nu) float64,
           params, memo, out (B,) float64) -> None

that writes ``log r(c_b, u)`` into ``out[b]``.  ``params`` is any numba-compatible, picklable
structure the kernel understands (a module-level ``typing.NamedTuple`` of scalars and arrays):
it carries every number the kernel needs, so that problems with different settings share one
compiled kernel and a worker process can rebuild the problem from a pickle.  The kernel never
writes into ``params``.  ``memo`` is scratch space the kernel may keep results in between calls
(``problem.new_memo()``; :func:`no_memo` for a problem that keeps none); it belongs to whoever
calls the kernel (each evaluator, each pool worker has its own), and a kernel must return exactly
what it would return with a fresh memo.  A state constraint handled by rejection writes ``-inf``.

A problem may also offer ``kernel_each``, the same log-reward with a control trajectory per
replicate ::

    kernel_each(x0 (B, nx), v (B, N, nv), u (K, N, nu), which (B,) int64, params, memo, out (B,))

writing ``log r(c_b, u[which[b]])`` into ``out[b]``, each row exactly (bit for bit) what
``kernel`` gives that row alone under ``u[which[b]]``.  The in-process evaluator then gathers the
evaluations of a whole SAME iteration, every chain's, into one call
(:func:`~ppc_flight.core.same_kernels.run_block_batched`): a cheap kernel overlaps or vectorises
rows that would otherwise be evaluated one short call after another.

A problem whose kernel can use a second core may also offer :meth:`HorizonProblem.anticipation`
(:class:`Anticipation`): helper threads that compute, into the memo, what the kernel will be
asked for next (:mod:`ppc_flight.core.taskboard`).
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ppc_flight.util.jit import kernel


@runtime_checkable
class StateSpaceModel(Protocol):
    """Controlled state-space model (1)-(2) over a batch of particles.

    Attributes: ``nx`` (state dimension), ``nu`` (control dimension).
    """

    nx: int
    nu: int

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` draws of ``x_0 ~ p(x_0)``, shape ``(n, nx)``."""

    def sample_transition(self, x: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw ``x_k ~ p(x_k | x_{k-1} = x[b], u_{k-1} = u)`` (3) for each row; ``x`` is ``(B, nx)``,
        ``u`` is ``(nu,)``; returns ``(B, nx)``."""

    def log_likelihood(self, y: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``log p(y | x[b])`` (5) for each row; ``y`` is ``(ny,)``, ``x`` is ``(B, nx)``; returns ``(B,)``."""


@runtime_checkable
class HorizonProblem(Protocol):
    """One planning horizon of N control intervals, for the SAME planner.

    Attributes: ``horizon`` (N), ``nx``, ``nu``, ``nv`` (disturbances per interval), ``u_low`` and
    ``u_high`` (``(nu,)`` control box, enforced by rejection, paper Section 4), ``kernel`` (the njit
    log-reward kernel above), ``params`` (its parameter structure) and :meth:`new_memo` (its memo
    factory).
    """

    horizon: int
    nx: int
    nu: int
    nv: int
    u_low: np.ndarray
    u_high: np.ndarray
    kernel: Any
    params: Any

    def sample_disturbances(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` draws of ``v = v_{k+1:k+N} ~ p(v)`` (11), shape ``(n, N, nv)``."""

    def new_memo(self) -> Any:
        """A fresh, empty ``memo`` for the kernel (:func:`no_memo` if it keeps none)."""

    # optional (module docstring): ``kernel_each``, the kernel with a control trajectory per
    # replicate; ``def anticipation(self) -> Anticipation | None``


class Anticipation(NamedTuple):
    """A problem's helper-thread protocol (:class:`~ppc_flight.core.evaluators.InProcessEvaluator`).

    ``kernel(x0, v, u, guesses, n_guesses, bound, params, memo)`` (njit) is called by
    :func:`~ppc_flight.core.same_kernels.run_block` before each control evaluation of a single
    chain resting at ``u`` (N, nu) with replicates ``x0`` (B, nx), ``v`` (B, N, nv):
    ``guesses[:n_guesses]`` (G, N, nu) are the controls the chain most likely evaluates next,
    earliest first, each move taken to end as most such moves did so far (the first is the one
    about to be evaluated, and ``bound``, an
    :class:`~ppc_flight.core.same_kernels.AcceptanceBound`, decides its move: the log-reward kernel
    may return -inf for that evaluation once :func:`~ppc_flight.core.same_kernels.rejected_by`
    proves the move rejected).  It may post them to the memo's
    :class:`~ppc_flight.core.taskboard.TaskBoard` (``board(memo)``), whose tasks
    ``helper(params, memo)`` (njit, ``nogil``) computes on each helper thread until the board's stop
    flag is set.  The log-reward kernel then uses a finished task instead of computing it, so the
    results are exactly those without helpers.  ``depth`` is G, the most guesses one call
    receives.
    """

    kernel: Any
    helper: Any
    board: Callable[[Any], Any]
    depth: int


@kernel
def no_anticipation(x0, v, u, guesses, n_guesses, bound, params, memo):
    """The :attr:`Anticipation.kernel` of a problem without helpers: does nothing."""


def no_memo() -> np.ndarray:
    """The ``memo`` of a kernel that keeps nothing between calls: an empty float64 array."""
    return np.empty(0)


def log_reward(problem: HorizonProblem, x0: np.ndarray, v: np.ndarray, u: np.ndarray,
               memo: Any = None) -> np.ndarray:
    """``log r(c_b, u)`` for replicates ``c_b = (x0[b], v[b])``: ``x0`` ``(B, nx)``, ``v`` ``(B, N, nv)``,
    ``u`` ``(N, nu)``; returns ``(B,)``.  A convenience around ``problem.kernel``; ``memo`` is the
    caller's (``problem.new_memo()``), a fresh one by default."""
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    v = np.ascontiguousarray(v, dtype=np.float64)
    u = np.ascontiguousarray(u, dtype=np.float64)
    out = np.empty(x0.shape[0])
    problem.kernel(x0, v, u, problem.params, problem.new_memo() if memo is None else memo, out)
    return out
