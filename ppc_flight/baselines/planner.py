"""What the baseline planners share: the expected-cost objective on common random numbers, the
control box, and the warm-up of a planner that compiles nothing.

Every baseline is a :class:`~ppc_flight.core.planner.Planner` (the one planner protocol)::

    plan = planner.plan(u_init (N, nu), replicates, y (ny,), rng, budget)    # -> Plan

run by the one receding-horizon controller on PPC's own particle filter, replicate hook and warm
starts (:meth:`~ppc_flight.core.controller.RecedingHorizonController.for_setting`), so a
comparison isolates the planner.  What every baseline planner optimises is the problem's own
expected horizon reward, estimated on ``R`` replicates ``c_r = (x0_r, v_r)`` drawn from the
replicates' start (the filter posterior, ``x0``) and the problem's disturbance sampler (``v``)::

    J(u) = -log (1/R) sum_r r(c_r, u) = -log mean_r exp(log r(c_r, u))          (paper (10)-(11))

with ``log r`` the problem's njit kernel (:func:`ppc_flight.core.model.log_reward`): the quantity
whose marginal maximiser (14) SAME samples for.  One draw of replicates per plan is shared by all
candidate trajectories (common random numbers), so candidates are ranked on identical draws.  A
state constraint handled by rejection makes ``log r = -inf`` for the replicates that leave the box;
``J`` is ``+inf`` only when all of them do.

Every baseline plans against a deadline (``anytime``; :class:`~ppc_flight.core.planner.Budget`).
The sampling planners (MPPI, CEM) then draw and score the candidates of each iteration in batches
of about ``1 / DEADLINE_BATCHES`` of the configured ones, reading the clock after each: iteration
``i`` of ``I`` goes on while another batch fits before its share ``t0 + (i + 1) / I * (deadline -
t0)`` of the time from the plan's start ``t0`` (:func:`~ppc_flight.core.planner.fits`), with at
least one batch and at most ``DEADLINE_HEADROOM`` times the configured candidates; the work is the
candidates of each iteration, and ``Budget(work=...)`` draws the same batches (each batch's draws
are the same in both).
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from ppc_flight.core.filter import FilterState
from ppc_flight.errors import PPCInputError
from ppc_flight.core.model import HorizonProblem
from ppc_flight.core.planner import DEADLINE_HEADROOM, Budget, Replicates, fits
from ppc_flight.harness.controllers import FIRST_FACTOR, baseline


class PlanOnce:
    """The warm-up of a planner whose only compiled code is the problem's kernel: one plan."""

    def warm_up(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
                rng: np.random.Generator) -> None:
        """One :meth:`plan` on the private stream ``rng`` (compiles the problem's kernel)."""
        self.plan(u_init, replicates, y, rng)


def optional_model(problem: HorizonProblem, method: str, baseline: str, what: str, kind: str):
    """``problem.<method>()``, the optional model a baseline plans on, or a one-line
    PPCInputError: the ``baseline`` needs ``what`` (a ``kind``) and the problem has no ``method``."""
    offer = getattr(problem, method, None)
    if offer is None:
        raise PPCInputError(f"the {baseline} baseline needs the horizon problem's {what}: "
                            f"{type(problem).__name__} has no {method}() (a {kind})")
    return offer()


def control_box(problem: HorizonProblem) -> tuple[np.ndarray, np.ndarray]:
    """The problem's control box ``(u_low, u_high)``, each ``(nu,)`` float64."""
    return (np.asarray(problem.u_low, dtype=np.float64),
            np.asarray(problem.u_high, dtype=np.float64))


def another_start(started: int, used: int, left: int) -> bool:
    """The multi-start rule of the gradient baselines (NMPC, iLQR): after ``started`` starts
    that took ``used`` iterations, another begins only while the ``left`` iterations are at
    least one and at least the mean a start has taken; the first always begins."""
    return started == 0 or (left >= 1 and left >= used / started)


def per_component(values, nu: int) -> np.ndarray:
    """One value for all ``nu`` control components, or one each: ``(nu,)``."""
    return np.broadcast_to(np.asarray(values, dtype=np.float64), (nu,)).copy()


#: against a deadline: the candidates of a batch, after each of which the clock is read, are
#: about 1 / this of the configured ones per iteration (module docstring)
DEADLINE_BATCHES = 16


class SamplingPlanner(PlanOnce):
    """What the sampling planners (MPPI, CEM) share: ``problem``, ``config``, the exploration std
    ``scale`` ``(nu,)`` (the config field named by ``scale_field``), the control box, the
    candidates of an iteration in batches (:meth:`candidates`; at least ``least_batch`` each), and
    the controller of the registry (:meth:`controller`: the knob sets the config field
    ``units_field``, the candidates per iteration)."""

    scale_field = "sigma"
    units_field = "samples"
    least_batch = 1

    #: plans against a deadline (module docstring)
    anytime = True

    def __init__(self, problem: HorizonProblem, config: Any):
        self.problem, self.config = problem, config
        self.scale = per_component(getattr(config, self.scale_field), problem.nu)
        self.low, self.high = control_box(problem)

    def clipped(self, u: np.ndarray) -> np.ndarray:
        """``u`` clipped to the control box (float64)."""
        return np.clip(np.asarray(u, dtype=np.float64), self.low, self.high)

    def candidates(self, centre: np.ndarray, spread: np.ndarray, cost_of: "ExpectedCost",
                   rng: np.random.Generator, budget: Budget | None, i: int, t0: float
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Iteration ``i``'s candidates ``clip(centre + spread * N(0, I))`` ``(K, N, nu)``
        (``centre`` ``(N, nu)``, ``spread`` broadcasting to it) and their costs ``(K,)`` under
        ``cost_of``, drawn and scored batch by batch (:meth:`batches`; ``t0`` the
        ``time.perf_counter()`` instant the plan began, s)."""
        v, cost = [], []
        for b in self.batches(budget, i, t0):
            v.append(np.clip(centre + spread * rng.standard_normal((b,) + centre.shape),
                             self.low, self.high))
            cost.append(cost_of(v[-1]))
        return np.concatenate(v), np.concatenate(cost)

    def batches(self, budget: Budget | None, i: int, t0: float):
        """The sizes of the batches of iteration ``i`` (module docstring), each one decided after
        the one before is scored: all the configured candidates at once (``budget`` None), the
        batches of the logged work ``budget.work[i]``, or batches until the iteration's share of
        ``budget.deadline``."""
        units, iterations = getattr(self.config, self.units_field), self.config.iterations
        if budget is None:
            yield units
            return
        if budget.work is not None and len(budget.work) != iterations:
            raise ValueError(f"the work {budget.work} has {len(budget.work)} iterations, "
                             f"the planner {iterations}")
        size = max(self.least_batch, -(-units // DEADLINE_BATCHES))
        top = budget.work[i] if budget.work is not None else DEADLINE_HEADROOM * units
        until = None if budget.work is not None else (
            t0 + (i + 1) / iterations * (budget.deadline - t0))
        done, pieces, began = 0, 0, time.perf_counter()
        while done < top and (until is None or fits(until, began, pieces, time.perf_counter())):
            yield min(size, top - done)
            done, pieces = done + min(size, top - done), pieces + 1

    @classmethod
    def controller(cls, setting, units: int, stack, config: Any):
        """The registry's builder: ``units`` of the knob; the exploration std is the config's
        ``scale_field`` in units of the setting's exploration std (per control, or one factor for
        all); the first horizon runs ``FIRST_FACTOR`` times the iterations of the later ones."""
        nu = len(setting.exploration_std)
        scale = per_component(getattr(config, cls.scale_field), nu) * np.asarray(
            setting.exploration_std, dtype=np.float64)
        later = replace(config, **{cls.units_field: units,
                                   cls.scale_field: tuple(float(v) for v in scale)})
        first = replace(later, iterations=FIRST_FACTOR * later.iterations)
        first_problem, later_problem = setting.problems
        return baseline(setting, cls(first_problem, first), cls(later_problem, later))


def draw_initial_states(posterior: FilterState, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` initial states ``(n, nx)`` drawn from the weighted particles (multinomial)."""
    idx = rng.choice(posterior.weights.shape[0], size=n, p=posterior.weights)
    return posterior.particles[idx]


class ExpectedCost:
    """``J(u)`` (module docstring) of many candidate trajectories on one draw of ``R`` replicates.

    ``x0`` ``(R, nx)``, ``v`` ``(R, N, nv)``; :meth:`__call__` takes ``u`` ``(K, N, nu)`` and returns
    ``(K,)`` costs (a Python loop over candidates, each one batched kernel call over the R
    replicates).
    """

    def __init__(self, problem: HorizonProblem, x0: np.ndarray, v: np.ndarray):
        self.problem = problem
        self.x0 = np.ascontiguousarray(x0, dtype=np.float64)
        self.v = np.ascontiguousarray(v, dtype=np.float64)
        self.memo = problem.new_memo()
        self.evaluations = 0

    @classmethod
    def draw(cls, problem: HorizonProblem, posterior: FilterState, replicates: int,
             rng: np.random.Generator) -> "ExpectedCost":
        """Replicates drawn from ``posterior`` (x0) and ``problem.sample_disturbances`` (v)."""
        x0 = draw_initial_states(posterior, replicates, rng)
        return cls(problem, x0, problem.sample_disturbances(replicates, rng))

    def __call__(self, u: np.ndarray) -> np.ndarray:
        u = np.ascontiguousarray(u, dtype=np.float64)
        n_rep = self.x0.shape[0]
        log_r = np.empty((u.shape[0], n_rep))
        kernel, params = self.problem.kernel, self.problem.params
        for k in range(u.shape[0]):
            kernel(self.x0, self.v, u[k], params, self.memo, log_r[k])
        self.evaluations += u.shape[0] * n_rep
        return -log_mean_exp(log_r)


def log_mean_exp(a: np.ndarray) -> np.ndarray:
    """``log mean_r exp(a[k, r])`` over the last axis, ``-inf`` where every entry is."""
    top = a.max(axis=1)
    safe = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        return safe + np.log(np.exp(a - safe[:, None]).mean(axis=1))
