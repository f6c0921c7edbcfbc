"""The F-16's particle filter: position-only uncertainty, optimal importance density (paper 5.2.1).

Model (state layout in :mod:`ppc_flight.terrain_following.problem`): over one control interval

    x_k = f(x_{k-1}, u_{k-1}) + [0 .. 0, v_k, 0 .. 0],   v_k ~ N(0, s_v^2 I_3) on (pn, pe, h)
    y_k = x_k + [0 .. 0, w_k, 0 .. 0],                   w_k ~ N(0, s_w^2 I_3) (GPS)

with every other state observed exactly (``s_v^2`` = 1 ft^2, ``s_w^2`` = 6 ft^2).  The non-navigation
states of the particles are therefore *set* to the observed ones (the filter conditions on them,
as the paper assumes).  For the navigation states the observation is linear-Gaussian, so the
optimal importance density (Doucet et al. 2000) is Gaussian::

    f_k(pos | x_{k-1}) = p(pos | x_{k-1}, y_k) = N(m + K (y - m), P I_3),
    m = f_pos(x_{k-1}, u_{k-1}),  K = s_v^2 / (s_v^2 + s_w^2),  P = s_v^2 s_w^2 / (s_v^2 + s_w^2)

with incremental weight ``p(y_k | x_{k-1}) = N(y_pos; m, (s_v^2 + s_w^2) I_3)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ppc_flight.core.filter import FilterState
from ppc_flight.core.resampling import multinomial
from ppc_flight.terrain_following.problem import NAV, NX_TF, TerrainFollowingProblem


def _log_normal3(d: np.ndarray, var: float) -> np.ndarray:
    """``log N(d; 0, var I_3)`` for rows of ``d`` (B, 3)."""
    return -0.5 * np.sum(d * d, axis=1) / var - 1.5 * math.log(2.0 * math.pi * var)


@dataclass(frozen=True)
class TFStateSpace:
    """The :class:`~ppc_flight.core.model.StateSpaceModel` of the filter.

    ``x_start`` (NX_TF,) is the first observation; the prior ``p(x_0)`` puts ``N(0, prior_var_ft2)``
    on its navigation states (the GPS variance by default) and takes the rest as observed.
    """

    problem: TerrainFollowingProblem
    x_start: np.ndarray
    prior_var_ft2: float

    nx: int = NX_TF
    nu: int = 4

    @property
    def noise_var_ft2(self) -> float:
        return self.problem.config.model.position_noise_var_ft2

    @property
    def gps_var_ft2(self) -> float:
        return self.problem.config.model.gps_noise_var_ft2

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        x = np.tile(self.x_start, (n, 1))
        x[:, NAV] += math.sqrt(self.prior_var_ft2) * rng.standard_normal((n, 3))
        return x

    def sample_transition(self, x: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        out = self.problem.predict(x, u)
        out[:, NAV] += math.sqrt(self.noise_var_ft2) * rng.standard_normal((x.shape[0], 3))
        return out

    def log_likelihood(self, y: np.ndarray, x: np.ndarray) -> np.ndarray:
        """GPS likelihood of the navigation states; the others are conditioned upon."""
        return _log_normal3(x[:, NAV] - y[NAV], self.gps_var_ft2)


@dataclass(frozen=True)
class OptimalProposal:
    """The optimal importance density of the linear-Gaussian position observation (module doc);
    a :class:`~ppc_flight.core.filter.Proposal`."""

    model: TFStateSpace

    def sample(self, x_prev, u_prev, y, rng):
        sv2, sw2 = self.model.noise_var_ft2, self.model.gps_var_ft2
        pred = self.model.problem.predict(x_prev, u_prev)
        m = pred[:, NAV]
        gain = sv2 / (sv2 + sw2)
        var = sv2 * sw2 / (sv2 + sw2)
        x = np.tile(y, (x_prev.shape[0], 1))
        x[:, NAV] = m + gain * (y[NAV] - m) + math.sqrt(var) * rng.standard_normal(m.shape)
        return x, _log_normal3(m - y[NAV], sv2 + sw2)


@dataclass(frozen=True)
class ObservedPredictive:
    """The predicted filter (12) for the SAME state sampler, with the exactly observed states of
    ``y`` (NX_TF,): ancestors from ``previous``, navigation states propagated with noise."""

    model: TFStateSpace
    previous: FilterState
    u_prev: np.ndarray
    y: np.ndarray

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        idx = multinomial(self.previous.weights, rng, n)
        nav = self.model.sample_transition(self.previous.particles[idx], self.u_prev, rng)[:, NAV]
        x = np.tile(self.y, (n, 1))
        x[:, NAV] = nav
        return x
