"""Car up the hill as a PPC problem: the state-space model for the particle filter and the
horizon problem for the SAME planner (paper Section 5.1).

* :class:`CarModel`: state ``x = (z, zdot)``, transition = one control interval of (20) with a fresh
  friction draw ``v ~ N(0.05, 0.02^2)``, observation ``y = x + w``,
  ``w ~ N(0, diag(0.01^2, 0.001^2))``, prior ``p(x_0) = N(start, diag(prior_std^2))``.
* :class:`CarHorizon`: N intervals, the replicate disturbance ``v`` is the friction sequence
  ``(N, 1)``, control box ``|u| <= u_max`` and the log-reward kernel (21);
  :func:`horizon_problems` gives the first horizon's and the later horizons' (``reward.q_scale_later``);
* :func:`setting`: the :class:`~ppc_flight.core.setting.Setting` every controller is built from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppc_flight.carhill import dynamics
from ppc_flight.carhill.config import CarHillConfig
from ppc_flight.core.model import log_reward, no_memo
from ppc_flight.core.setting import Setting
from ppc_flight.core.system import GaussianNoise, SimulatedModel


class CarModel(SimulatedModel):
    """The true car and the filter's model of it (:class:`~ppc_flight.core.system.SimulatedModel`
    of :func:`~ppc_flight.carhill.dynamics.transition`, the plant bounds from
    ``model.plant_bounds``): the friction ``v ~ N(friction_mean, friction_std^2)`` of each
    interval, ``y = x + w``, the prior around ``model.start``."""

    def __init__(self, config: CarHillConfig):
        m = config.model
        super().__init__(dynamics.transition,
                         dynamics.pack_params(m, config.reward, m.plant_bounds), nu=1,
                         start=m.start, prior_std=m.prior_std,
                         disturbance=GaussianNoise((m.friction_mean,), (m.friction_std,)),
                         obs_std=m.obs_std)
        self.config = config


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

    def symbolic(self):
        """The same horizon problem in CasADi symbols, for gradient NMPC
        (:func:`~ppc_flight.carhill.symbolic.symbolic_model`)."""
        from ppc_flight.carhill.symbolic import symbolic_model

        return symbolic_model(self.params, self.config.model.friction_mean)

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


def setting(cfg: CarHillConfig) -> Setting:
    """Car-hill as every controller sees it (the later horizons' reward as PPC's,
    ``reward.q_scale_later``); the first horizon starts from all-zero controls and the baselines
    explore with std ``u_max / 2``."""
    first, later = horizon_problems(cfg)
    return Setting(CarModel(cfg), first, cfg.planner, np.zeros((cfg.planner.horizon, 1)),
                   (0.5 * cfg.model.u_max,), later_problem=later)
