"""The F-16's particle filter: uncertain positions (paper 5.2.1) and online model mismatch.

**State** (layout in :mod:`ppc_flight.terrain_following.problem`): the paper's filter is uncertain
only in the navigation states; every other state is observed exactly.  We add the five mismatch
parameters ``theta = x[MISMATCH]`` (force and pitching biases, aileron/rudder control power) as
unknown, slowly varying states with a random-walk prior.  Over one control interval::

    theta_k = theta_{k-1} + w_k,                        w_k ~ N(0, diag(walk_sd^2))
    x_k = f(x_{k-1}, u_{k-1}; theta_k) + [0 .. 0, v_k, 0 .. 0],   v_k ~ N(0, s_v^2 I_3) on (pn, pe, h)
    y_k = x_k + [0 .. 0, w'_k, 0 .. 0],                 w'_k ~ N(0, s_w^2 I_3) (GPS)

with ``s_v^2`` = 1 ft^2, ``s_w^2`` = 6 ft^2 and ``theta_0 ~ N(prior_mean, diag(prior_sd^2))``.
The non-navigation states of every particle are *set* to the observed ones (the filter conditions
on them, as the paper assumes).  What the observation says about ``theta`` is the unmodelled part
of their change: the exactly observed airspeed, angles and rates ``c in (VT, alpha, beta, p, q,
r)`` at ``t_k`` against their prediction ``f_c(x_{k-1}, u_{k-1}; theta_k)`` from the observed
``x_{k-1}``, with the unmodelled dynamics as Gaussian innovations of standard deviation
``sigma_c`` (``mismatch.innovation``)::

    p(y_c,k | x_{k-1}, theta_k) = prod_c N(y_c,k; f_c(x_{k-1}, u_{k-1}; theta_k), sigma_c^2).

**Proposal**: ``theta_k`` from its random walk (bootstrap), then for the navigation states the
optimal importance density of their linear-Gaussian observation (Doucet et al. 2000)::

    f_k(pos | x_{k-1}, theta_k) = N(m + K (y - m), P I_3),   m = f_pos(x_{k-1}, u_{k-1}; theta_k),
    K = s_v^2 / (s_v^2 + s_w^2),  P = s_v^2 s_w^2 / (s_v^2 + s_w^2)

with incremental weight ``N(y_pos; m, (s_v^2 + s_w^2) I_3) prod_c N(y_c; f_c, sigma_c^2)``.  Each
particle is rolled out with its own ``theta`` (``problem.predict(per_row=True)``).  With
``mismatch.estimate = false``, ``theta`` is held at its prior mean, the innovation factor is
constant and dropped, and the filter is the paper's.

**Replicates** (:class:`ReplicateSource`, the controller's ``replicates`` hook): on the general
path every replicate starts from a posterior particle with its own ``theta`` (and the predictive
(12) propagates it); on the structure path, whose one nominal rollout serves every replicate of a
call, the replicates plan with the posterior mean of ``theta`` (the prior mean at k = 0, where
``y_0`` carries no information on it).  ``experiments/f16_terrain_following.py`` reports the
posterior spread that this neglects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.core.filter import FilterState, PriorMixture
from ppc_flight.core.resampling import multinomial
from ppc_flight.terrain_following.config import TFMismatchConfig
from ppc_flight.terrain_following.problem import (MISMATCH, NAV, NX_TF, TerrainFollowingProblem,
                                                  mismatch_prior_mean)

#: the exactly observed states whose unmodelled change is the evidence on the mismatch
INNOVATION_STATES = np.array([sl.VT, sl.ALPHA, sl.BETA, sl.P, sl.Q, sl.R])


def _log_normal3(d: np.ndarray, var: float) -> np.ndarray:
    """``log N(d; 0, var I_3)`` for rows of ``d`` (B, 3)."""
    return -0.5 * np.sum(d * d, axis=1) / var - 1.5 * math.log(2.0 * math.pi * var)


@dataclass(frozen=True)
class MismatchPrior:
    """The mismatch parameters' prior and random walk, ``(5,)`` each in the parameters' units
    (``problem.MISMATCH_NAMES``), and the innovation scales ``(6,)`` of ``INNOVATION_STATES`` in
    state units (ft/s, rad, rad/s).  ``estimate = False`` holds them at ``mean``."""

    estimate: bool
    mean: np.ndarray
    prior_sd: np.ndarray
    walk_sd: np.ndarray
    innovation_sd: np.ndarray

    @classmethod
    def from_config(cls, config: TFMismatchConfig, mean: np.ndarray) -> "MismatchPrior":
        """From the ``[mismatch]`` section and the prior ``mean`` (``problem.mismatch_prior_mean``)."""
        params = config.parameters()
        i, rad = config.innovation, math.radians
        return cls(bool(config.estimate), np.asarray(mean, dtype=np.float64),
                   np.array([p.prior_sd for p in params]), np.array([p.walk_sd for p in params]),
                   np.array([i.vt_fps, rad(i.alpha_deg), rad(i.beta_deg), rad(i.p_dps),
                             rad(i.q_dps), rad(i.r_dps)]))


@dataclass(frozen=True)
class TFStateSpace:
    """The :class:`~ppc_flight.core.model.StateSpaceModel` of the filter (module docstring).

    ``x_start`` (NX_TF,) is the first observation; the prior ``p(x_0)`` puts ``N(0, prior_var_ft2)``
    on its navigation states (the GPS variance by default), ``mismatch``'s prior on the mismatch
    parameters, and takes the rest as observed.
    """

    problem: TerrainFollowingProblem
    x_start: np.ndarray
    prior_var_ft2: float
    mismatch: MismatchPrior

    nx: int = NX_TF
    nu: int = 4

    @property
    def noise_var_ft2(self) -> float:
        return self.problem.config.model.position_noise_var_ft2

    @property
    def gps_var_ft2(self) -> float:
        return self.problem.config.model.gps_noise_var_ft2

    @property
    def shared_mismatch(self) -> bool:
        """Whether the replicates plan with the posterior mean of the mismatch (structure path
        while estimating; module docstring)."""
        return self.mismatch.estimate and self.problem.params.rollout.structure

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        x = np.tile(self.x_start, (n, 1))
        x[:, NAV] += math.sqrt(self.prior_var_ft2) * rng.standard_normal((n, 3))
        x[:, MISMATCH] = self.mismatch.mean
        if self.mismatch.estimate:
            x[:, MISMATCH] += self.mismatch.prior_sd * rng.standard_normal((n, MISMATCH.size))
        return x

    def walk(self, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``x`` (B, NX_TF) with ``theta_k = theta_{k-1} + w_k`` (a copy; unchanged when the
        mismatch is not estimated)."""
        x = np.array(x, dtype=np.float64)
        if self.mismatch.estimate:
            x[:, MISMATCH] += self.mismatch.walk_sd * rng.standard_normal((x.shape[0], MISMATCH.size))
        return x

    def predict(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``f(x, u; theta)`` (B, NX_TF): one rollout per row while the rows' ``theta`` differ."""
        return self.problem.predict(x, u, per_row=self.mismatch.estimate)

    def sample_transition(self, x: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        out = self.predict(self.walk(x, rng), u)
        out[:, NAV] += math.sqrt(self.noise_var_ft2) * rng.standard_normal((x.shape[0], 3))
        return out

    def log_likelihood(self, y: np.ndarray, x: np.ndarray) -> np.ndarray:
        """GPS likelihood of the navigation states; the others are conditioned upon."""
        return _log_normal3(x[:, NAV] - y[NAV], self.gps_var_ft2)

    def log_innovation(self, y: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        """``log prod_c N(y_c; predicted_c, sigma_c^2)`` over ``INNOVATION_STATES`` for rows of
        ``predicted`` (B, NX_TF): the evidence of ``y`` (NX_TF,) on each row's mismatch."""
        sd = self.mismatch.innovation_sd
        d = (predicted[:, INNOVATION_STATES] - y[INNOVATION_STATES]) / sd
        return -0.5 * np.sum(d * d, axis=1) - float(np.sum(np.log(sd))) \
            - 0.5 * INNOVATION_STATES.size * math.log(2.0 * math.pi)


def state_space(problem: TerrainFollowingProblem, x_start: np.ndarray, aircraft: str,
                prior_var_ft2: float | None = None) -> TFStateSpace:
    """The filter's model for ``problem`` flying ``aircraft`` ('f16' or 'f16sl'): the mismatch
    prior of ``problem.config.mismatch`` around ``mismatch_prior_mean``, the position prior
    ``prior_var_ft2`` (default: the GPS variance) around ``x_start`` (NX_TF,)."""
    config = problem.config
    prior = MismatchPrior.from_config(config.mismatch, mismatch_prior_mean(config, aircraft))
    var = config.model.gps_noise_var_ft2 if prior_var_ft2 is None else prior_var_ft2
    return TFStateSpace(problem, np.asarray(x_start, dtype=np.float64), float(var), prior)


def mismatch_moments(posterior: FilterState) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and standard deviation ``(5,)`` each of the mismatch parameters."""
    theta = posterior.particles[:, MISMATCH]
    mean = posterior.weights @ theta
    var = posterior.weights @ (theta - mean) ** 2
    return mean, np.sqrt(np.maximum(var, 0.0))


@dataclass(frozen=True)
class OptimalProposal:
    """The random walk for the mismatch, then the optimal importance density of the linear-Gaussian
    position observation (module doc); a :class:`~ppc_flight.core.filter.Proposal`."""

    model: TFStateSpace

    def sample(self, x_prev, u_prev, y, rng):
        sv2, sw2 = self.model.noise_var_ft2, self.model.gps_var_ft2
        x_walk = self.model.walk(x_prev, rng)
        pred = self.model.predict(x_walk, u_prev)
        m = pred[:, NAV]
        gain = sv2 / (sv2 + sw2)
        var = sv2 * sw2 / (sv2 + sw2)
        x = np.tile(y, (x_prev.shape[0], 1))
        x[:, NAV] = m + gain * (y[NAV] - m) + math.sqrt(var) * rng.standard_normal(m.shape)
        x[:, MISMATCH] = x_walk[:, MISMATCH]
        log_w = _log_normal3(m - y[NAV], sv2 + sw2)
        if self.model.mismatch.estimate:
            log_w = log_w + self.model.log_innovation(y, pred)
        return x, log_w


@dataclass(frozen=True)
class ObservedPredictive:
    """The predicted filter (12) for the SAME state sampler, with the exactly observed states of
    ``y`` (NX_TF,): ancestors from ``previous``, mismatch walked and navigation states propagated
    with noise; with ``mismatch`` (5,) given, every draw takes that mismatch instead (structure
    path: one nominal rollout for all)."""

    model: TFStateSpace
    previous: FilterState
    u_prev: np.ndarray
    y: np.ndarray
    mismatch: np.ndarray | None = None

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        idx = multinomial(self.previous.weights, rng, n)
        ancestors = self.previous.particles[idx]
        if self.mismatch is None:
            nxt = self.model.sample_transition(ancestors, self.u_prev, rng)
        else:
            ancestors[:, MISMATCH] = self.mismatch
            nxt = self.model.problem.predict(ancestors, self.u_prev)
            nxt[:, NAV] += math.sqrt(self.model.noise_var_ft2) * rng.standard_normal((n, 3))
        x = np.tile(self.y, (n, 1))
        x[:, NAV] = nxt[:, NAV]
        x[:, MISMATCH] = nxt[:, MISMATCH]
        return x


@dataclass(frozen=True)
class _WithMismatch:
    """Draws of ``sampler`` with every row's mismatch set to ``mismatch`` (5,)."""

    sampler: object
    mismatch: np.ndarray

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        x = self.sampler.sample(n, rng)
        x[:, MISMATCH] = self.mismatch
        return x


@dataclass(frozen=True)
class ReplicateSource:
    """Where the planner's replicates come from at each control instant (the controller's
    ``replicates`` hook, :class:`~ppc_flight.core.controller.RecedingHorizonController`): the
    posterior they start from and the predictive (12) they are proposed from, with the observed
    states of ``y`` and, on the structure path, the posterior mean of the mismatch (module doc)."""

    model: TFStateSpace

    def __call__(self, previous: FilterState | None, posterior: FilterState,
                 u_prev: np.ndarray | None, y: np.ndarray):
        shared = None
        if self.model.shared_mismatch:
            shared = self.model.mismatch.mean if previous is None else mismatch_moments(posterior)[0]
        if previous is None:
            predictive = PriorMixture(self.model)
            if shared is not None:
                predictive = _WithMismatch(predictive, shared)
        else:
            predictive = ObservedPredictive(self.model, previous, u_prev, y, shared)
        if shared is not None:
            particles = posterior.particles.copy()
            particles[:, MISMATCH] = shared
            posterior = replace(posterior, particles=particles)
        return posterior, predictive
