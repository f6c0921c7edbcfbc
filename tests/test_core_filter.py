"""Particle filter against the Kalman filter on a linear-Gaussian model; resampling unbiasedness."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from ppc_flight.core.filter import ParticleFilter
from ppc_flight.core.resampling import multinomial, systematic

A, B, QV, RV, M0, P0 = 0.9, 0.5, 0.3 ** 2, 0.4 ** 2, 1.0, 0.5 ** 2


@dataclass(frozen=True)
class LinearGaussian:
    """x_k = A x_{k-1} + B u + N(0, QV);  y_k = x_k + N(0, RV);  x_0 ~ N(M0, P0)."""

    nx: int = 1
    nu: int = 1

    def sample_initial(self, n, rng):
        return M0 + np.sqrt(P0) * rng.standard_normal((n, 1))

    def sample_transition(self, x, u, rng):
        return A * x + B * u[0] + np.sqrt(QV) * rng.standard_normal(x.shape)

    def log_likelihood(self, y, x):
        return -0.5 * (y[0] - x[:, 0]) ** 2 / RV - 0.5 * np.log(2 * np.pi * RV)


def kalman(ys, us):
    """Exact filtering means, variances and log p(y_{0:T})."""
    m, p, ll, means = M0, P0, 0.0, []
    for k, y in enumerate(ys):
        if k > 0:
            m, p = A * m + B * us[k - 1], A * A * p + QV
        s = p + RV
        ll += -0.5 * (y - m) ** 2 / s - 0.5 * np.log(2 * np.pi * s)
        gain = p / s
        m, p = m + gain * (y - m), (1 - gain) * p
        means.append(m)
    return np.array(means), ll


def simulate(rng, T=25):
    us = np.sin(np.arange(T))
    x = M0 + np.sqrt(P0) * rng.standard_normal()
    ys = []
    for k in range(T):
        if k > 0:
            x = A * x + B * us[k - 1] + np.sqrt(QV) * rng.standard_normal()
        ys.append(x + np.sqrt(RV) * rng.standard_normal())
    return np.array(ys), us


def run_pf(ys, us, n, seed, resampling="systematic", threshold=1.0):
    rng = np.random.default_rng(seed)
    pf = ParticleFilter(LinearGaussian(), n, resampling=resampling, resample_threshold=threshold)
    state = pf.initialise(ys[:1], rng)
    means = [state.mean()[0]]
    for k in range(1, len(ys)):
        state = pf.update(state, us[k - 1:k], ys[k:k + 1], rng)
        means.append(state.mean()[0])
    return np.array(means), state.log_likelihood


@pytest.mark.parametrize("resampling,threshold", [("systematic", 1.0), ("multinomial", 0.5)])
def test_particle_filter_matches_kalman_with_shrinking_error(resampling, threshold):
    ys, us = simulate(np.random.default_rng(7))
    kf_means, kf_ll = kalman(ys, us)
    errors = {}
    for n in (50, 2000):
        runs = [run_pf(ys, us, n, seed, resampling, threshold) for seed in range(8)]
        errors[n] = (np.sqrt(np.mean([(m - kf_means) ** 2 for m, _ in runs])),
                     np.sqrt(np.mean([(ll - kf_ll) ** 2 for _, ll in runs])))
    post_sd = 0.25  # steady-state Kalman posterior sd of this model is ~0.24
    # Monte Carlo error ~ sd / sqrt(N): ~0.005 sd at N = 2000; 1/sqrt(40) = 6.3x smaller than at 50
    assert errors[2000][0] < 0.1 * post_sd
    assert errors[2000][0] < errors[50][0] / 3
    # log-likelihood over 25 steps: measured RMS 0.15 (systematic) / 0.26 (multinomial, ESS 0.5)
    assert errors[2000][1] < 0.4
    assert errors[2000][1] < errors[50][1] / 2.5


@pytest.mark.parametrize("scheme", [systematic, multinomial])
def test_resampling_is_unbiased(scheme):
    rng = np.random.default_rng(3)
    w = rng.dirichlet(np.ones(7) * 0.7)
    reps = 20000
    counts = np.zeros(7)
    for _ in range(reps):
        counts += np.bincount(scheme(w, rng), minlength=7)
    expected = 7 * w
    # multinomial variance N w (1 - w) per draw bounds systematic's; 5 standard errors
    se = np.sqrt(7 * w * (1 - w) / reps)
    assert np.all(np.abs(counts / reps - expected) < 5 * se + 1e-12)


def test_systematic_offspring_counts_are_floor_or_ceil_of_nw():
    rng = np.random.default_rng(0)
    w = rng.dirichlet(np.ones(10))
    for _ in range(200):
        c = np.bincount(systematic(w, rng), minlength=10)
        assert np.all((c == np.floor(10 * w)) | (c == np.ceil(10 * w)))
