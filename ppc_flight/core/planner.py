"""The one planner protocol: what every controller of the harness plans with (paper Section 3).

At control instant k a planner maps a warm-start control trajectory and the replicate
distributions of the horizon to a plan::

    plan = planner.plan(u_init (N, nu), replicates, y_k (ny,), rng, budget)   # -> Plan
    plan.u (N, nu);  plan.info (the planner's diagnostics);  plan.evaluations (rollouts used)
    plan.work (the work done, e.g. (iterations,));  plan.converged

and keeps nothing on itself between calls.  ``budget`` (:class:`Budget`, optional) says how much
the plan may spend: None is the planner's configured work (its knob, fixed: the same seed gives
the same plan on any machine); ``Budget(deadline=t)`` makes an **anytime** planner stop its work
at the wall-clock instant ``t`` (``time.perf_counter()``), checking the clock between its
iterations or batches; ``Budget(work=plan.work)`` redoes exactly the work a logged plan did,
without the clock, so a plan made against a deadline replays bit for bit.  A planner that plans
against deadlines says so with a class attribute ``anytime = True``; against a deadline it does
at most :data:`DEADLINE_HEADROOM` times its configured work (a gradient method: until its starts
run out), and begins another piece of work (a block of iterations, a batch, an iteration, a start)
only where :func:`time_for_more` says it fits.  :class:`Replicates` says where the
replicates ``c = (x_k, v)`` of the horizon come from: ``start``, the filter ``{x~_k, W_k}`` that
new replicates start from (the baselines draw their initial states from it), and ``proposal``,
the sampler of the predicted filter (12) that SAME's state sampler proposes from (Algorithm 2).
The disturbances ``v`` come from the horizon problem's own ``sample_disturbances`` (11).

The SAME planner (:class:`~ppc_flight.core.same.SamePlanner`) and every baseline (MPPI, CEM, NMPC
in :mod:`ppc_flight.baselines`) implement :class:`Planner`; the one filtering receding-horizon
controller (:class:`~ppc_flight.core.controller.RecedingHorizonController`) runs any of them.
A new planner is one class with :meth:`Planner.plan` and :meth:`Planner.warm_up` (and one entry
in the controller registry, :mod:`ppc_flight.harness.controllers`).
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ppc_flight.core.filter import FilterState

#: against a deadline: an anytime planner does at most this many times its configured work
DEADLINE_HEADROOM = 4


def time_for_more(deadline: float, now: float, piece_s: float | None, share: float = 0.5) -> bool:
    """Whether an anytime planner begins another piece of its work (a block of iterations, a
    batch, an iteration, a start) at ``now`` (a ``time.perf_counter()`` instant, s) when a piece
    takes ``piece_s`` (s, measured: the mean so far; None before the first, which always begins):
    while the time left before ``deadline`` is at least ``share`` of a piece.  A half, for pieces
    that are done whole, ends a plan as near its deadline as its pieces allow, as often a little
    early as a little late (stopping only once the deadline has passed ends half a piece late on
    average); a whole one for a piece that is cut at the deadline but cannot end before its least
    cost (a gradient method's start: its first iteration).

    >>> time_for_more(10.0, 12.0, None), time_for_more(10.0, 8.0, 2.0), time_for_more(10.0, 9.5, 2.0)
    (True, True, False)
    >>> time_for_more(10.0, 8.5, 2.0), time_for_more(10.0, 8.5, 2.0, share=1.0)
    (True, False)
    """
    return piece_s is None or deadline - now >= share * piece_s


def fits(deadline: float, began: float, pieces: int, now: float) -> bool:
    """:func:`time_for_more` for pieces alike, ``pieces`` of them done since ``began``: their mean
    time is the next one's."""
    return time_for_more(deadline, now, (now - began) / pieces if pieces else None)


class Sampler(Protocol):
    """Draws ``n`` states ``(n, nx)`` from a distribution (e.g. the predicted filter (12))."""

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray: ...


class Replicates(NamedTuple):
    """Where the replicates ``c = (x_k, v)`` of one horizon come from (module docstring):
    ``start`` the filter posterior ``{x~_k, W_k}`` new replicates start from, ``proposal`` the
    sampler of the independent proposal (12) of Algorithm 2."""

    start: FilterState
    proposal: Sampler


class Budget(NamedTuple):
    """What one plan may spend (module docstring): ``deadline``, a ``time.perf_counter()``
    instant (s) where an anytime planner stops, or ``work``, the :attr:`Plan.work` of a logged
    plan to redo exactly (the clock ignored).  At most one of the two is set."""

    deadline: float | None = None
    work: tuple[int, ...] | None = None


class Plan(NamedTuple):
    """A planned horizon: the control trajectory ``u`` ``(N, nu)`` (``u[0]`` is applied, the rest
    warm-starts the next horizon), the planner's diagnostics ``info`` (SAME:
    :class:`~ppc_flight.core.same.SameDiagnostics`; a baseline: a dict; None for a replayed step),
    the number of horizon ``evaluations`` it used (log-rewards of one replicate each), the
    ``work`` it did in the units of its knob (a tuple of counts, e.g. SAME ``(iterations,)``, MPPI
    the samples of each update, NMPC the iterations of each start: what ``Budget(work=...)``
    redoes) and whether it stopped before its deadline because it had ``converged`` with no
    further start to try (a gradient method)."""

    u: np.ndarray
    info: Any = None
    evaluations: int = 0
    work: tuple[int, ...] = ()
    converged: bool = False


@runtime_checkable
class Planner(Protocol):
    """A planner of one horizon (module docstring)."""

    def plan(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
             rng: np.random.Generator, budget: Budget | None = None) -> Plan:
        """Plan from the warm start ``u_init`` ``(N, nu)`` after observing ``y``, within
        ``budget`` (None: the configured work)."""

    def warm_up(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
                rng: np.random.Generator) -> None:
        """Compile (or build) whatever :meth:`plan` would, at little cost; changes no later
        result (``rng`` is a private stream)."""


#: ``replicates(previous, posterior, u_prev, y) -> (start, proposal)``: a problem's replicate
#: distributions at control instant k from the filter at k - 1 (``previous``; None at k = 0), the
#: filter at k, the applied ``u_{k-1}`` and the observation ``y_k``
#: (:meth:`~ppc_flight.core.controller.RecedingHorizonController.replicates_at`)
ReplicateHook = Callable[[FilterState | None, FilterState, np.ndarray | None, np.ndarray],
                         tuple[FilterState, Sampler]]
