"""The cross-entropy method, CEM (Rubinstein 1999; as an MPC planner e.g. Chua et al. 2018), on the
problem's own reward.

Around the mean ``m`` ``(N, nu)`` (the warm start) with per-entry spread ``s`` (``init_std``)::

    for it = 1..iterations:
        V_k = clip(m + s * N(0, I), u_low, u_high)      k = 1..population
        E   = the elite_fraction * population V_k of least J(V_k)   (at least 2)
        m <- alpha m + (1 - alpha) mean(E);   s <- max(alpha s + (1 - alpha) std(E), std_floor)

``J(u) = -log mean_r r(c_r, u)`` is the expected-reward cost of
:mod:`ppc_flight.baselines.planner`, on ``replicates`` replicates drawn afresh every iteration;
``alpha = momentum`` (0: the plain refit).  The plan is the final mean ``m``, clipped to the box.
The floor ``std_floor`` keeps the search from collapsing before the last iteration.

>>> CEMConfig(elite_fraction=0.0)
Traceback (most recent call last):
...
ppc_flight.errors.ConfigError: elite_fraction = 0.0 is out of range: allowed (0.0, 1.0] (fraction of the population refitted to)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ppc_flight.baselines.planner import ExpectedCost, SamplingPlanner
from ppc_flight.harness.controllers import ControllerSpec
from ppc_flight.core.planner import Budget, Plan, Replicates
from ppc_flight.util.validation import param, validate


@dataclass(frozen=True)
class CEMConfig:
    """CEM's settings (module docstring)."""

    population: int = param(128, lo=2, doc="candidate trajectories per iteration")
    elite_fraction: float = param(0.1, lo=0.0, hi=1.0, lo_open=True,
                                  doc="fraction of the population refitted to")
    iterations: int = param(4, lo=1, doc="refits per plan")
    replicates: int = param(8, lo=1, doc="R: replicates (x0, v) each candidate is scored on")
    init_std: tuple[float, ...] = param((1.0,), lo=0.0, lo_open=True,
                                        doc="initial spread per control component (one for "
                                            "all); the registry's controller reads it in units "
                                            "of the problem's exploration std")
    std_floor: float = param(0.05, lo=0.0, doc="floor on the refitted spread")
    momentum: float = param(0.0, lo=0.0, hi=1.0, hi_open=True,
                            doc="alpha: weight of the previous mean/spread in each refit")

    def __post_init__(self):
        validate(self)

    @property
    def elites(self) -> int:
        """The number of elites of the population (:meth:`elites_of`)."""
        return self.elites_of(self.population)

    def elites_of(self, candidates: int) -> int:
        """The number of elites of ``candidates`` scored ones: the ``elite_fraction`` of them,
        at least 2 and at most all.

        >>> CEMConfig(elite_fraction=0.1).elites_of(128), CEMConfig().elites_of(8)
        (13, 2)
        """
        return min(candidates, max(2, int(round(self.elite_fraction * candidates))))


class CEMPlanner(SamplingPlanner):
    """CEM on ``problem`` with a :class:`CEMConfig` (a
    :class:`~ppc_flight.core.planner.Planner`)."""

    scale_field = "init_std"
    units_field = "population"
    least_batch = 2

    def plan(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
             rng: np.random.Generator, budget: Budget | None = None) -> Plan:
        """The ``iterations`` refits from ``u_init`` ``(N, nu)``, each on ``population``
        candidates (with a ``budget``: the batches of :meth:`~SamplingPlanner.batches`, at least
        2 each; the elites then the ``elite_fraction`` of those scored,
        :meth:`CEMConfig.elites_of`).  ``info``: per refit the ``elite_cost`` (mean J of the
        elites) and the mean spread ``std``; ``work`` the candidates of each refit."""
        c = self.config
        mean = self.clipped(u_init)
        std = np.broadcast_to(self.scale, mean.shape).copy()
        t0 = time.perf_counter()
        evaluations, elite_costs, spreads, work = 0, [], [], []
        for i in range(c.iterations):
            cost_of = ExpectedCost.draw(self.problem, replicates.start, c.replicates, rng)
            v, cost = self.candidates(mean, std, cost_of, rng, budget, i, t0)
            evaluations += cost_of.evaluations
            work.append(cost.size)
            elites = c.elites_of(cost.size)
            elite = v[np.argsort(cost, kind="stable")[:elites]]
            mean = c.momentum * mean + (1 - c.momentum) * elite.mean(axis=0)
            std = np.maximum(c.momentum * std + (1 - c.momentum) * elite.std(axis=0), c.std_floor)
            elite_costs.append(float(np.sort(cost)[:elites].mean()))
            spreads.append(float(std.mean()))
        return Plan(np.clip(mean, self.low, self.high),
                    {"elite_cost": elite_costs, "std": spreads}, evaluations, tuple(work))


def search(trial, base: CEMConfig, nu: int) -> dict:
    """CEM's hyperparameters for ``ppc-flight tune``: the elite fraction, the refits per plan,
    the initial spread per control (a factor of the problem's exploration std), the momentum and
    the replicates."""
    return {"elite_fraction": trial.suggest_float("elite_fraction", 0.02, 0.5, log=True),
            "iterations": trial.suggest_int("iterations", 1, 8),
            "init_std": [trial.suggest_float(f"init_std_{i}", 0.1, 10.0, log=True)
                         for i in range(nu)],
            "momentum": trial.suggest_float("momentum", 0.0, 0.9),
            "replicates": trial.suggest_int("replicates", 1, 16, log=True)}


#: the registry entry (entry point ``ppc_flight.controllers``)
CONTROLLER = ControllerSpec("cem", "population", 4, 1_000_000, CEMPlanner.controller,
                            settings=CEMConfig(), search=search, anytime=True)
