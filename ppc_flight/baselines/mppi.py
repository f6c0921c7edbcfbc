"""Model predictive path integral control, MPPI (Williams et al. 2017, "Information theoretic MPC
for model-based reinforcement learning", Algorithm 2), on the problem's own reward.

One iteration around the nominal trajectory ``U`` ``(N, nu)``::

    eps_k ~ N(0, diag(sigma^2))  (k = 1..K, each (N, nu));   V_k = clip(U + eps_k, u_low, u_high)
    eps_k <- V_k - U                                      (the noise actually applied, as pytorch_mppi)
    S_k = J(V_k) + gamma * lambda * sum_t U_t' diag(sigma^-2) eps_k,t
    w_k = exp(-(S_k - min_j S_j) / lambda) / sum_j (...)                 (temperature lambda)
    U <- clip(U + smooth(sum_k w_k eps_k), u_low, u_high)

``J(u) = -log mean_r r(c_r, u)`` is the expected-reward cost of
:mod:`ppc_flight.baselines.planner` on ``replicates`` replicates drawn afresh every iteration.
``gamma = control_cost`` in [0, 1] weighs Williams' control-cost term (1: as in the paper and
pytorch_mppi; its fixed point minimises ``J(u) + lambda |u / sigma|^2 / 2``, a zero-centred prior;
0, the default: the fixed point of a quadratic ``J`` is its minimiser).  ``smooth`` is a centred
moving average over time of width ``smoothing`` (1 = none): a low-pass on the *update*, simpler
than pytorch_mppi's SMPPI (which samples in the derivative space of the controls).  Warm start by
shifting is the controller's (:class:`~ppc_flight.core.controller.RecedingHorizonController`).

>>> MPPIConfig(samples=0)
Traceback (most recent call last):
...
ppc_flight.errors.ConfigError: samples = 0 is out of range: allowed [1, inf) (K: sampled control sequences per iteration)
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
class MPPIConfig:
    """MPPI's settings (module docstring)."""

    samples: int = param(256, lo=1, doc="K: sampled control sequences per iteration")
    iterations: int = param(1, lo=1, doc="updates of the nominal per plan")
    replicates: int = param(8, lo=1, doc="R: replicates (x0, v) each sequence is scored on")
    sigma: tuple[float, ...] = param((1.0,), lo=0.0, lo_open=True,
                                     doc="exploration noise std per control component (one for "
                                         "all); the registry's controller reads it in units of "
                                         "the problem's exploration std")
    temperature: float = param(1.0, lo=0.0, lo_open=True, doc="lambda")
    control_cost: float = param(0.0, lo=0.0, hi=1.0, doc="gamma: weight of the control-cost term")
    smoothing: int = param(1, lo=1, doc="width of the moving average on the update (1 = none)")

    def __post_init__(self):
        validate(self)


def moving_average(du: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average over the time axis of ``du`` ``(N, nu)`` (edges: shorter windows).

    >>> moving_average(np.array([[0.], [3.], [0.]]), 3).ravel().tolist()
    [1.5, 1.0, 1.5]
    """
    if width <= 1:
        return du
    n, half = du.shape[0], width // 2
    c = np.concatenate([np.zeros((1, du.shape[1])), np.cumsum(du, axis=0)])
    lo = np.clip(np.arange(n) - half, 0, n)
    hi = np.clip(np.arange(n) + width - half, 0, n)
    return (c[hi] - c[lo]) / (hi - lo)[:, None]


class MPPIPlanner(SamplingPlanner):
    """MPPI on ``problem`` with a :class:`MPPIConfig` (a
    :class:`~ppc_flight.core.planner.Planner`)."""

    scale_field = "sigma"

    def plan(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
             rng: np.random.Generator, budget: Budget | None = None) -> Plan:
        """The ``iterations`` updates from ``u_init`` ``(N, nu)``, each on ``samples`` sequences
        (with a ``budget``: the batches of :meth:`~SamplingPlanner.batches`).  ``info``: per
        update the ``best_cost`` and the ``ess`` of the weights; ``work`` the sequences of each
        update."""
        c = self.config
        u = self.clipped(u_init)
        t0 = time.perf_counter()
        evaluations, best_costs, ess, work = 0, [], [], []
        for i in range(c.iterations):
            cost_of = ExpectedCost.draw(self.problem, replicates.start, c.replicates, rng)
            v, cost = self.candidates(u, self.scale, cost_of, rng, budget, i, t0)
            eps = v - u
            evaluations += cost_of.evaluations
            work.append(cost.size)
            if c.control_cost:
                cost = cost + c.control_cost * c.temperature * np.einsum(
                    "tj,ktj->k", u / self.scale ** 2, eps)
            finite = np.isfinite(cost)
            if not finite.any():
                best_costs.append(np.inf)
                ess.append(0.0)
                continue
            z = np.where(finite, -(cost - cost[finite].min()) / c.temperature, -np.inf)
            w = np.exp(z)
            w /= w.sum()
            u = np.clip(u + moving_average(np.einsum("k,ktj->tj", w, eps), c.smoothing),
                        self.low, self.high)
            best_costs.append(float(cost[finite].min()))
            ess.append(float(1.0 / np.sum(w * w)))
        return Plan(u, {"best_cost": best_costs, "ess": ess}, evaluations, tuple(work))


def search(trial, base: MPPIConfig, nu: int) -> dict:
    """MPPI's hyperparameters for ``ppc-flight tune``: the noise per control (a factor of the
    problem's exploration std), the temperature, the smoothing of the update, the replicates and
    the updates per plan."""
    return {"sigma": [trial.suggest_float(f"sigma_{i}", 0.1, 10.0, log=True) for i in range(nu)],
            "temperature": trial.suggest_float("temperature", 1e-3, 1e2, log=True),
            "smoothing": trial.suggest_int("smoothing", 1, 7),
            "replicates": trial.suggest_int("replicates", 1, 16, log=True),
            "iterations": trial.suggest_int("iterations", 1, 4)}


#: the registry entry (entry point ``ppc_flight.controllers``)
CONTROLLER = ControllerSpec("mppi", "samples", 2, 1_000_000, MPPIPlanner.controller,
                            settings=MPPIConfig(), search=search, anytime=True)
