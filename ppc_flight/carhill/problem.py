"""Car up the hill as a PPC problem: the state-space model for the particle filter and the
horizon problem for the SAME planner (paper Section 5.1).

* :class:`CarModel`: state ``x = (z, zdot)``, transition = one control interval of (20) with a fresh
  friction draw ``v ~ N(0.05, 0.02^2)``, observation ``y = x + w``,
  ``w ~ N(0, diag(0.01^2, 0.001^2))``, prior ``p(x_0) = N(start, diag(prior_std^2))``.
* :class:`CarHorizon`: N intervals, the replicate disturbance ``v`` is the friction sequence
  ``(N, 1)``, control box ``|u| <= u_max`` and the log-reward kernel (21);
  :func:`horizon_problems` gives the first horizon's and the later horizons' (``reward.q_scale_later``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppc_flight.carhill import dynamics
from ppc_flight.carhill.config import CarHillConfig
from ppc_flight.core.model import log_reward, no_memo


@dataclass(frozen=True)
class CarModel:
    """The true car and the filter's model of it (plant bounds from ``model.plant_bounds``)."""

    config: CarHillConfig
    nx: int = 2
    nu: int = 1

    @property
    def params(self) -> dynamics.CarParams:
        """The kernels' parameters with the plant's bound treatment (``model.plant_bounds``)."""
        return dynamics.pack_params(self.config.model, self.config.reward,
                                    self.config.model.plant_bounds)

    def sample_friction(self, n: int, rng: np.random.Generator) -> np.ndarray:
        m = self.config.model
        return m.friction_mean + m.friction_std * rng.standard_normal(n)

    def sample_initial(self, n, rng):
        m = self.config.model
        return np.asarray(m.start) + np.asarray(m.prior_std) * rng.standard_normal((n, 2))

    def sample_transition(self, x, u, rng):
        x = np.ascontiguousarray(x, dtype=np.float64)
        out = np.empty_like(x)
        dynamics.step_batch(x, np.full(x.shape[0], float(np.ravel(u)[0])),
                            self.sample_friction(x.shape[0], rng), self.params, out)
        return out

    def observe(self, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``y = x + w`` for one state ``x`` ``(2,)``."""
        return x + np.asarray(self.config.model.obs_std) * rng.standard_normal(2)

    def log_likelihood(self, y, x):
        s = np.asarray(self.config.model.obs_std)
        e = (x - y) / s
        return -0.5 * np.sum(e * e, axis=1) - np.sum(np.log(s)) - np.log(2 * np.pi)


@dataclass(frozen=True)
class CarHorizon:
    """The planning problem of one horizon; picklable (workers rebuild the kernel by reference)."""

    config: CarHillConfig
    nx: int = 2
    nu: int = 1
    nv: int = 1

    @property
    def horizon(self) -> int:
        return self.config.planner.horizon

    @property
    def u_low(self) -> np.ndarray:
        return np.array([-self.config.model.u_max])

    @property
    def u_high(self) -> np.ndarray:
        return np.array([self.config.model.u_max])

    @property
    def kernel(self):
        return dynamics.log_reward_kernel

    @property
    def kernel_each(self):
        """The kernel with a control trajectory per replicate (the core's optional contract)."""
        return dynamics.log_reward_each_kernel

    @property
    def params(self) -> dynamics.CarParams:
        """The kernel's parameters with the planner's state box (``reward.box``) and its
        treatment (``reward.constraint``)."""
        return dynamics.planner_params(self.config)

    def new_memo(self) -> np.ndarray:
        """The kernel keeps no memo."""
        return no_memo()

    def sample_disturbances(self, n, rng):
        m = self.config.model
        return m.friction_mean + m.friction_std * rng.standard_normal((n, self.horizon, 1))

    def deterministic_log_reward(self, x0: np.ndarray, u: np.ndarray) -> float:
        """``log r`` of ``u`` ``(N, 1)`` from ``x0`` ``(2,)`` with the nominal friction (the problem
        the DP reference solves)."""
        v = np.full((1, self.horizon, 1), self.config.model.friction_mean)
        return float(log_reward(self, np.asarray(x0, dtype=np.float64)[None], v, u)[0])


def horizon_problems(cfg: CarHillConfig) -> tuple[CarHorizon, CarHorizon]:
    """The first horizon's problem and the later horizons' (:meth:`CarHillConfig.later_horizons`:
    Q scaled by ``reward.q_scale_later``); one object twice where the factor is 1."""
    first = CarHorizon(cfg)
    later = cfg.later_horizons()
    return first, first if later is cfg else CarHorizon(later)
