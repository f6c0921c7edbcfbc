"""The F-16's particle filter: uncertain positions (paper 5.2.1) and online model mismatch.

**State** (layout in :mod:`ppc_flight.terrain_following.state`): the paper's filter is uncertain
only in the navigation states; every other state is observed exactly.  We add the nine mismatch
parameters ``theta = x[MISMATCH]`` (corrections of the forces, pitching and rolling moments and the
engine, aileron/rudder control power) as unknown, slowly varying states with a random-walk prior.
Over one control interval::

    theta_k = theta_{k-1} + w_k,                        w_k ~ N(0, Q),  Q = diag(walk_sd^2)
    x_k = f(x_{k-1}, u_{k-1}; theta_k) + [0 .. 0, v_k, 0 .. 0],   v_k ~ N(0, s_v^2 I_3) on (pn, pe, h)
    y_k = x_k + [0 .. 0, w'_k, 0 .. 0],                 w'_k ~ N(0, s_w^2 I_3) (GPS)

with ``s_v^2`` = 1 ft^2, ``s_w^2`` = 6 ft^2 and ``theta_0 ~ N(prior_mean, P_0 = diag(prior_sd^2))``.
The non-navigation states of every particle are *set* to the observed ones (the filter conditions
on them, as the paper assumes).  What the observation says about ``theta`` is the unmodelled part
of their change: the exactly observed airspeed, angles and rates ``c in (VT, alpha, beta, p, q,
r)`` at ``t_k`` against their prediction from the observed ``x_{k-1}``, with the unmodelled
dynamics as Gaussian innovations ``R = diag(sigma_c^2)`` (``mismatch.innovation``)::

    y_c,k = f_c(x_{k-1}, u_{k-1}; theta_k) + e_k,   e_k ~ N(0, R).

**Marginalised filter** (:class:`TFFilter`; Schoen, Gustafsson & Nordlund 2005): that evidence
depends on ``theta`` and on the observed states, which every particle shares (the positions
enter only through the atmosphere's altitude, a few ft apart), so the posterior of ``theta`` is
one and the same for every particle, and Gaussian to first order: an extended Kalman filter with
the Jacobian ``H = d f_c / d theta`` by forward differences (one rollout per parameter)::

    P- = P + Q,   S = H P- H' + R,   K = P- H' S^-1,
    theta^ += K (y_c - f_c(x_{k-1}, u; theta^)),   P = (I - K H) P- (I - K H)' + K R K'

runs beside the particles, which carry the positions (the paper's filter, now with
``f(.; theta^_k)``) and, each, a draw of ``theta`` from ``N(theta^_k, P_k)``.  With
``wind_estimate.estimate`` a second Kalman filter (:mod:`~ppc_flight.terrain_following.wind`)
estimates the steady wind from the positions in the same way, and the particles and the planner
move with its posterior mean ``w^_k`` (``x[WIND]``; zero when it is not estimated).  The navigation
states use the optimal importance density of their linear-Gaussian observation (Doucet et al.
2000)::

    f_k(pos | x_{k-1}) = N(m + K_p (y - m), P_p I_3),   m = f_pos(x_{k-1}, u_{k-1}; theta^_k),
    K_p = s_v^2 / (s_v^2 + s_w^2),  P_p = s_v^2 s_w^2 / (s_v^2 + s_w^2)

with incremental weight ``N(y_pos; m, (s_v^2 + s_w^2) I_3)``; the evidence ``N(e; 0, S)`` of the
observed states is common to all particles and enters only the likelihood estimate.  With
``mismatch.estimate = false`` the parameters are held at their prior means and the filter is the
paper's.

**Replicates** (:class:`ReplicateSource`, the controller's ``replicates`` hook): on the general
path every replicate starts from a posterior particle with its own draw of ``theta`` (and the
predictive (12) walks it on); on the structure path, whose one nominal rollout serves every
replicate of a call, the replicates plan with the posterior mean ``theta^_k``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.core.filter import FilterState, ParticleFilter, PriorMixture
from ppc_flight.core.resampling import multinomial
from ppc_flight.terrain_following.config import TFMismatchConfig
from ppc_flight.terrain_following.problem import TerrainFollowingProblem
from ppc_flight.terrain_following.state import MISMATCH, NAV, NX_TF, WIND, mismatch_prior_mean
from ppc_flight.terrain_following.wind import WindKalman

#: the exactly observed states whose unmodelled change is the evidence on the mismatch
INNOVATION_STATES = np.array([sl.VT, sl.ALPHA, sl.BETA, sl.P, sl.Q, sl.R])
#: forward-difference step of the Jacobian, as a fraction of each parameter's prior sd
JACOBIAN_STEP = 1e-3


def _log_normal3(d: np.ndarray, var: float) -> np.ndarray:
    """``log N(d; 0, var I_3)`` for rows of ``d`` (B, 3)."""
    return -0.5 * np.sum(d * d, axis=1) / var - 1.5 * math.log(2.0 * math.pi * var)


@dataclass(frozen=True)
class MismatchPrior:
    """The mismatch parameters' prior and random walk, ``(9,)`` each in the parameters' units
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
    parameters, calm air on the wind, and takes the rest as observed.  ``wind`` is the wind's
    Kalman filter (``None``: not estimated, calm air).
    """

    problem: TerrainFollowingProblem
    x_start: np.ndarray
    prior_var_ft2: float
    mismatch: MismatchPrior
    wind: WindKalman | None = None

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
        x[:, WIND] = 0.0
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

    def sample_transition(self, x: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``theta`` walked, then ``f(x, u; theta)`` per row, then the position noise."""
        out = self.problem.predict(self.walk(x, rng), u, per_row=self.mismatch.estimate)
        out[:, NAV] += math.sqrt(self.noise_var_ft2) * rng.standard_normal((x.shape[0], 3))
        return out

    def log_likelihood(self, y: np.ndarray, x: np.ndarray) -> np.ndarray:
        """GPS likelihood of the navigation states; the others are conditioned upon."""
        return _log_normal3(x[:, NAV] - y[NAV], self.gps_var_ft2)


def state_space(problem: TerrainFollowingProblem, x_start: np.ndarray, aircraft: str,
                prior_var_ft2: float | None = None) -> TFStateSpace:
    """The filter's model for ``problem`` flying ``aircraft`` ('f16' or 'f16sl'): the mismatch
    prior of ``problem.config.mismatch`` around ``mismatch_prior_mean``, the position prior
    ``prior_var_ft2`` (default: the GPS variance) around ``x_start`` (NX_TF,), and the wind's
    filter of ``problem.config.wind_estimate`` when it estimates the wind."""
    config = problem.config
    m = config.model
    prior = MismatchPrior.from_config(config.mismatch, mismatch_prior_mean(config, aircraft))
    var = m.gps_noise_var_ft2 if prior_var_ft2 is None else prior_var_ft2
    wind = (WindKalman(config.wind_estimate, m.control_interval_s, m.position_noise_var_ft2,
                       m.gps_noise_var_ft2) if config.wind_estimate.estimate else None)
    return TFStateSpace(problem, np.asarray(x_start, dtype=np.float64), float(var), prior, wind)


@dataclass(frozen=True)
class MismatchKalman:
    """The extended Kalman filter of the mismatch parameters (module docstring)."""

    model: TFStateSpace

    def initial(self) -> tuple[np.ndarray, np.ndarray]:
        """``theta^_0`` (9,) and ``P_0`` (9, 9): the prior (0 when not estimated)."""
        m = self.model.mismatch
        return m.mean.copy(), np.diag(m.prior_sd ** 2 if m.estimate else np.zeros(m.mean.size))

    def update(self, mean: np.ndarray, cov: np.ndarray, x_prev: np.ndarray, u_prev: np.ndarray,
               y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """``(theta^_k, P_k, log N(e; 0, S))`` from ``theta^_{k-1}``, ``P_{k-1}``, the observed
        state ``x_prev`` (NX_TF,) at ``t_{k-1}``, the applied ``u_prev`` (4,) and ``y`` (NX_TF,)."""
        m = self.model.mismatch
        p_pred = cov + np.diag(m.walk_sd ** 2)
        steps = JACOBIAN_STEP * m.prior_sd
        rows = np.tile(x_prev, (1 + MISMATCH.size, 1))
        rows[:, MISMATCH] = mean
        rows[1:, MISMATCH] += np.diag(steps)
        pred = self.model.problem.predict(rows, u_prev, per_row=True)[:, INNOVATION_STATES]
        h = ((pred[1:] - pred[0]) / steps[:, None]).T                        # (6, 9)
        e = y[INNOVATION_STATES] - pred[0]
        r = np.diag(m.innovation_sd ** 2)
        s = h @ p_pred @ h.T + r
        gain = np.linalg.solve(s, h @ p_pred).T                              # (9, 6)
        a = np.eye(MISMATCH.size) - gain @ h
        new_cov = a @ p_pred @ a.T + gain @ r @ gain.T                       # Joseph form
        log_evidence = -0.5 * (e @ np.linalg.solve(s, e) + np.linalg.slogdet(2.0 * np.pi * s)[1])
        return mean + gain @ e, 0.5 * (new_cov + new_cov.T), float(log_evidence)


@dataclass(frozen=True)
class TFFilterState(FilterState):
    """The particles (positions, each with a draw of the mismatch) and the Kalman posteriors of
    the mismatch, ``mismatch_mean`` (9,), ``mismatch_cov`` (9, 9), and of the positions and wind,
    ``wind_mean`` (6,), ``wind_cov`` (6, 6) (:mod:`~ppc_flight.terrain_following.wind`; zeros
    when the wind is not estimated)."""

    mismatch_mean: np.ndarray
    mismatch_cov: np.ndarray
    wind_mean: np.ndarray
    wind_cov: np.ndarray

    @property
    def wind(self) -> np.ndarray:
        """The posterior mean of the wind (3,), ft/s (north, east, down; grid frame)."""
        return self.wind_mean[3:]


def _draws(mean: np.ndarray, cov: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``(n, 9)`` draws of ``N(mean, cov)``."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    corr = cov / np.outer(np.where(sd > 0, sd, 1.0), np.where(sd > 0, sd, 1.0))
    chol = np.linalg.cholesky(corr + 1e-12 * np.eye(mean.size))
    return mean + (rng.standard_normal((n, mean.size)) @ chol.T) * sd


@dataclass(frozen=True)
class OptimalProposal:
    """The optimal importance density of the linear-Gaussian position observation under the
    mismatch estimate ``mismatch_mean`` (9,), each new particle with a draw of ``N(mismatch_mean,
    mismatch_cov)`` (module doc), and in the ``wind`` (3,) ft/s; a
    :class:`~ppc_flight.core.filter.Proposal`.  Without them, the particles' own."""

    model: TFStateSpace
    mismatch_mean: np.ndarray | None = None
    mismatch_cov: np.ndarray | None = None
    wind: np.ndarray | None = None

    def sample(self, x_prev, u_prev, y, rng):
        sv2, sw2 = self.model.noise_var_ft2, self.model.gps_var_ft2
        x_prev = np.array(x_prev, dtype=np.float64)
        if self.mismatch_mean is not None:
            x_prev[:, MISMATCH] = self.mismatch_mean
        if self.wind is not None:
            x_prev[:, WIND] = self.wind
        pred = self.model.problem.predict(x_prev, u_prev,
                                          per_row=self.mismatch_mean is None and self.model.mismatch.estimate)
        m = pred[:, NAV]
        gain = sv2 / (sv2 + sw2)
        var = sv2 * sw2 / (sv2 + sw2)
        x = np.tile(y, (x_prev.shape[0], 1))
        x[:, NAV] = m + gain * (y[NAV] - m) + math.sqrt(var) * rng.standard_normal(m.shape)
        x[:, MISMATCH] = x_prev[:, MISMATCH]
        x[:, WIND] = x_prev[:, WIND]
        if self.mismatch_mean is not None and self.model.mismatch.estimate:
            x[:, MISMATCH] = _draws(self.mismatch_mean, self.mismatch_cov, x.shape[0], rng)
        return x, _log_normal3(m - y[NAV], sv2 + sw2)


class TFFilter:
    """The marginalised filter of the module docstring around the core particle filter
    ``particles`` (its model a :class:`TFStateSpace`): ``initialise``, ``update`` and
    ``predictive`` as the core filter's, returning :class:`TFFilterState`."""

    def __init__(self, particles: ParticleFilter):
        self.particles = particles
        self.model: TFStateSpace = particles.model
        self.kalman = MismatchKalman(self.model)
        self.n_particles = particles.n_particles

    def initialise(self, y0: np.ndarray, rng: np.random.Generator) -> TFFilterState:
        """Step 0: the particle prior; the mismatch's prior (``y_0`` says nothing about it)."""
        state = self.particles.initialise(y0, rng)
        mean, cov = self.kalman.initial()
        wind = self.model.wind
        wind_mean, wind_cov = (wind.initial(y0[NAV]) if wind is not None
                               else (np.zeros(6), np.zeros((6, 6))))
        return TFFilterState(state.particles, state.weights, state.log_likelihood, state.ess,
                             mean, cov, wind_mean, wind_cov)

    def update(self, state: TFFilterState, u_prev: np.ndarray, y: np.ndarray,
               rng: np.random.Generator) -> TFFilterState:
        """The Kalman step of the mismatch from the observed ``x_{k-1}``, the wind's from the
        model's air-relative displacement under the new mismatch estimate, then the particles'
        step under both."""
        mean, cov, log_evidence = state.mismatch_mean, state.mismatch_cov, 0.0
        x_prev = state.mean()
        if self.model.mismatch.estimate:
            mean, cov, log_evidence = self.kalman.update(mean, cov, x_prev, u_prev, y)
        wind_mean, wind_cov = state.wind_mean, state.wind_cov
        if self.model.wind is not None:
            row = x_prev[None, :].copy()
            row[:, MISMATCH] = mean
            row[:, WIND] = 0.0
            displacement = self.model.problem.predict(row, u_prev)[0, NAV] - x_prev[NAV]
            wind_mean, wind_cov = self.model.wind.update(wind_mean, wind_cov, displacement,
                                                         y[NAV])
        new = self.particles.update(state, u_prev, y, rng,
                                    proposal=OptimalProposal(self.model, mean, cov,
                                                             wind_mean[3:]))
        return TFFilterState(new.particles, new.weights, new.log_likelihood + log_evidence,
                             new.ess, mean, cov, wind_mean, wind_cov)

    def predictive(self, state: TFFilterState, u_prev: np.ndarray):
        return self.particles.predictive(state, u_prev)


def mismatch_moments(posterior: TFFilterState) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and standard deviation ``(9,)`` each of the mismatch parameters."""
    return posterior.mismatch_mean, np.sqrt(np.maximum(np.diag(posterior.mismatch_cov), 0.0))


@dataclass(frozen=True)
class ObservedPredictive:
    """The predicted filter (12) for the SAME state sampler, with the exactly observed states of
    ``y`` (NX_TF,): ancestors from ``previous``, mismatch walked and navigation states propagated
    with noise in the ``wind`` (3,) ft/s; with ``mismatch`` (9,) given, every draw takes that
    mismatch instead (structure path: one nominal rollout for all)."""

    model: TFStateSpace
    previous: FilterState
    u_prev: np.ndarray
    y: np.ndarray
    wind: np.ndarray
    mismatch: np.ndarray | None = None

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        idx = multinomial(self.previous.weights, rng, n)
        ancestors = self.previous.particles[idx]
        ancestors[:, WIND] = self.wind
        if self.mismatch is None:
            nxt = self.model.sample_transition(ancestors, self.u_prev, rng)
        else:
            ancestors[:, MISMATCH] = self.mismatch
            nxt = self.model.problem.predict(ancestors, self.u_prev)
            nxt[:, NAV] += math.sqrt(self.model.noise_var_ft2) * rng.standard_normal((n, 3))
        x = np.tile(self.y, (n, 1))
        x[:, NAV] = nxt[:, NAV]
        x[:, MISMATCH] = nxt[:, MISMATCH]
        x[:, WIND] = self.wind
        return x


@dataclass(frozen=True)
class _WithShared:
    """Draws of ``sampler`` with every row's wind set to ``wind`` (3,) and, when given, its
    mismatch to ``mismatch`` (9,)."""

    sampler: object
    wind: np.ndarray
    mismatch: np.ndarray | None

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        x = self.sampler.sample(n, rng)
        x[:, WIND] = self.wind
        if self.mismatch is not None:
            x[:, MISMATCH] = self.mismatch
        return x


@dataclass(frozen=True)
class ReplicateSource:
    """Where the planner's replicates come from at each control instant (the controller's
    ``replicates`` hook, :class:`~ppc_flight.core.controller.RecedingHorizonController`): the
    posterior they start from and the predictive (12) they are proposed from, with the observed
    states of ``y``, the posterior mean of the wind and, on the structure path, of the mismatch
    (module doc)."""

    model: TFStateSpace

    def __call__(self, previous: TFFilterState | None, posterior: TFFilterState,
                 u_prev: np.ndarray | None, y: np.ndarray):
        shared = posterior.mismatch_mean if self.model.shared_mismatch else None
        wind = posterior.wind
        if previous is None:
            predictive = _WithShared(PriorMixture(self.model), wind, shared)
        else:
            predictive = ObservedPredictive(self.model, previous, u_prev, y, wind, shared)
        if shared is not None:
            particles = posterior.particles.copy()
            particles[:, MISMATCH] = shared
            posterior = replace(posterior, particles=particles)
        return posterior, predictive
