"""Particle filter for the controlled state-space model (paper Section 2, Steps 0-2).

Step 0 draws ``x~_0 ~ f_0`` and weights ``w_0 ∝ p(y_0 | x~_0) p(x~_0) / f_0(x~_0)``; Step 1
resamples; Step 2 propagates ``x~_k ~ f_k(x_k | x_{k-1})`` and weights

    w_k ∝ p(y_k | x~_k) p(x~_k | x_{k-1}, u_{k-1}) / f_k(x~_k | x_{k-1}).

The default proposal is the bootstrap one, ``f_k = p(x_k | x_{k-1}, u_{k-1})``, for which the weight
is the likelihood alone.  A problem may supply another :class:`Proposal` (the F-16 uses the optimal
importance density of a linear-Gaussian observation).  The filter also gives the likelihood estimate
``log p^(y_{0:k} | u_{0:k-1})`` (a sum of ``log sum_i W_{k-1,i} exp(log w_k,i)``) and the
predicted-filter mixture (12) that the SAME state sampler (Algorithm 2) proposes from:

    p(x_k | y_{0:k-1}) ≈ sum_i W_{k-1}^[i] p(x_k | x~_{k-1}^[i], u_{k-1}).          (12)

Resampling happens when ESS < ``resample_threshold * I`` (1.0: every step, as the paper).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ppc_flight.core.model import StateSpaceModel
from ppc_flight.core.resampling import SCHEMES, effective_sample_size, normalise_log_weights
from ppc_flight.errors import ConfigError


@dataclass(frozen=True)
class FilterState:
    """The weighted particle set ``{x~_k^[i], W_k^[i]}`` at time k (before resampling).

    ``particles`` ``(I, nx)``, ``weights`` ``(I,)`` normalised, ``log_likelihood`` the running
    estimate of ``log p(y_{0:k} | u_{0:k-1})``, ``ess`` the effective sample size of ``weights``.
    """

    particles: np.ndarray
    weights: np.ndarray
    log_likelihood: float
    ess: float

    def mean(self) -> np.ndarray:
        """Filtering mean (9), ``(nx,)``."""
        return self.weights @ self.particles

    def covariance(self) -> np.ndarray:
        """Filtering covariance, ``(nx, nx)``."""
        d = self.particles - self.mean()
        return (d * self.weights[:, None]).T @ d


class Proposal(Protocol):
    """An importance proposal ``f_k``; returns new particles and their incremental log-weights."""

    def sample(self, x_prev: np.ndarray, u_prev: np.ndarray, y: np.ndarray,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``x_prev`` ``(I, nx)`` -> (``x`` ``(I, nx)``, ``log_w`` ``(I,)``) with
        ``log_w = log p(y|x) + log p(x|x_prev,u_prev) - log f(x|x_prev)``."""


@dataclass(frozen=True)
class BootstrapProposal:
    """``f_k = p(x_k | x_{k-1}, u_{k-1})``: incremental weight ``p(y_k | x_k)``."""

    model: StateSpaceModel

    def sample(self, x_prev, u_prev, y, rng):
        x = self.model.sample_transition(x_prev, u_prev, rng)
        return x, self.model.log_likelihood(y, x)


@dataclass(frozen=True)
class PriorMixture:
    """``p(x_0)``: the predicted filter at k = 0, before any observation."""

    model: StateSpaceModel

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, nx)`` draws."""
        return self.model.sample_initial(n, rng)


@dataclass(frozen=True)
class PredictiveMixture:
    """The predicted filter (12): pick ancestor ``i`` with probability ``W_{k-1}^[i]``, then draw
    ``x_k ~ p(x_k | x~_{k-1}^[i], u_{k-1})``."""

    model: StateSpaceModel
    previous: FilterState
    u_prev: np.ndarray

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, nx)`` draws."""
        idx = SCHEMES["multinomial"](self.previous.weights, rng, n)
        return self.model.sample_transition(self.previous.particles[idx], self.u_prev, rng)


class ParticleFilter:
    """Sequential importance resampling filter over a :class:`StateSpaceModel`.

    ``n_particles`` is I; ``resampling`` one of ``"systematic"``, ``"multinomial"``;
    ``resample_threshold`` in (0, 1]: resample when ESS < threshold * I.
    """

    def __init__(self, model: StateSpaceModel, n_particles: int, *, resampling: str = "systematic",
                 resample_threshold: float = 1.0, proposal: Proposal | None = None):
        if n_particles < 1:
            raise ConfigError(f"n_particles = {n_particles} is out of range: allowed [1, inf)")
        if resampling not in SCHEMES:
            raise ConfigError(f"resampling = {resampling!r} is not allowed: choose one of "
                              f"{', '.join(map(repr, SCHEMES))}")
        if not 0.0 < resample_threshold <= 1.0:
            raise ConfigError(f"resample_threshold = {resample_threshold} is out of range: "
                              "allowed (0, 1]")
        self.model = model
        self.n_particles = n_particles
        self._resample = SCHEMES[resampling]
        self.resample_threshold = resample_threshold
        self.proposal = proposal if proposal is not None else BootstrapProposal(model)

    def _weigh(self, particles: np.ndarray, log_w: np.ndarray, log_likelihood: float) -> FilterState:
        if not np.all(np.isfinite(particles)):
            raise FloatingPointError("non-finite particle state in the particle filter")
        m = np.max(log_w)
        w = normalise_log_weights(log_w)
        increment = m + np.log(np.sum(np.exp(log_w - m)))
        return FilterState(particles, w, log_likelihood + float(increment), effective_sample_size(w))

    def initialise(self, y0: np.ndarray, rng: np.random.Generator) -> FilterState:
        """Step 0 with ``f_0 = p(x_0)``: weights ``p(y_0 | x~_0)``."""
        x = self.model.sample_initial(self.n_particles, rng)
        log_w = self.model.log_likelihood(y0, x) - np.log(self.n_particles)
        return self._weigh(x, log_w, 0.0)

    def update(self, state: FilterState, u_prev: np.ndarray, y: np.ndarray,
               rng: np.random.Generator, proposal: Proposal | None = None) -> FilterState:
        """Steps 1-2: resample (if ESS is low), propagate with the proposal (``proposal``, else the
        filter's), weigh with ``y_k``."""
        if state.ess < self.resample_threshold * self.n_particles:
            idx = self._resample(state.weights, rng)
            x_prev, log_prev = state.particles[idx], np.full(self.n_particles, -np.log(self.n_particles))
        else:
            x_prev, log_prev = state.particles, np.log(state.weights)
        x, log_inc = (proposal or self.proposal).sample(x_prev, np.asarray(u_prev, dtype=float), y, rng)
        return self._weigh(x, log_prev + log_inc, state.log_likelihood)

    def predictive(self, state: FilterState, u_prev: np.ndarray) -> PredictiveMixture:
        """The mixture (12) for time k+1 from the filter at time k and the applied ``u_k``."""
        return PredictiveMixture(self.model, state, np.asarray(u_prev, dtype=float))
