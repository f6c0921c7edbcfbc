"""The F-16 particle filter (optimal importance density) against a Kalman filter on the position
channel, which is linear-Gaussian when the atmosphere is frozen (the increment of the navigation
states then does not depend on the position)."""

import math

import numpy as np

from ppc_flight.core.filter import ParticleFilter
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.terrain_following.filter import ObservedPredictive, OptimalProposal, state_space
from ppc_flight.terrain_following.state import NAV, NX_SL
from f16_tf_cases import flat_terrain, small_config, straight_problem


def test_particle_filter_matches_kalman_filter_on_positions():
    cfg = small_config(atmosphere="frozen", estimate_mismatch=False)
    problem, x_true, u_trim = straight_problem(cfg, flat_terrain(), alt_m=300.0)
    q, r, p0 = 1.0, 6.0, 6.0
    rng_sim, rng_pf = np.random.default_rng(11), np.random.default_rng(12)
    u = u_trim.copy()
    u[sl.AILERON] += 0.5                        # a gentle roll: a curved, not straight, path

    def observe(x):
        y = x.copy()
        y[NAV] += math.sqrt(r) * rng_sim.standard_normal(3)
        return y

    y = observe(x_true)
    model = state_space(problem, y, "f16sl", p0)
    n = 4000
    pf = ParticleFilter(model, n, proposal=OptimalProposal(model))
    post = pf.initialise(y, rng_pf)
    # Kalman filter per axis; prior N(y_0, p0) then y_0 itself (as the particle filter's prior)
    m, p = y[NAV].copy(), p0
    loglik = np.sum(-0.5 * (y[NAV] - m) ** 2 / (p + r) - 0.5 * np.log(2 * np.pi * (p + r)))
    k = p / (p + r)
    m, p = m + k * (y[NAV] - m), (1 - k) * p
    y_prev = y
    for _ in range(8):
        delta = problem.predict(y_prev[None], u)[0, NAV] - y_prev[NAV]
        x_true = problem.predict(x_true[None], u)[0]
        x_true[NAV] += math.sqrt(q) * rng_sim.standard_normal(3)
        y = observe(x_true)
        # the SAME proposal mixture (12) has the Kalman prediction as its law
        pred = ObservedPredictive(model, post, u, y, np.zeros(3)).sample(20000, rng_pf)
        m_pred, p_pred = m + delta, p + q
        np.testing.assert_allclose(pred[:, NAV].mean(axis=0), m_pred, atol=0.25)
        np.testing.assert_allclose(pred[:, NAV].var(axis=0), p_pred, rtol=0.1)
        np.testing.assert_array_equal(pred[:, NX_SL:], np.tile(y[NX_SL:], (20000, 1)))
        post = pf.update(post, u, y, rng_pf)
        loglik += np.sum(-0.5 * (y[NAV] - m_pred) ** 2 / (p_pred + r)
                         - 0.5 * np.log(2 * np.pi * (p_pred + r)))
        k = p_pred / (p_pred + r)
        m, p = m_pred + k * (y[NAV] - m_pred), (1 - k) * p_pred
        mean = post.mean()[NAV]
        var = np.diag(post.covariance())[NAV]
        np.testing.assert_allclose(mean, m, atol=0.25)   # Monte Carlo error ~0.03-0.1 ft
        np.testing.assert_allclose(var, p, rtol=0.15)
        # the exactly observed states are the observation's
        np.testing.assert_array_equal(post.particles[:, sl.VT], y[sl.VT])
        y_prev = y
    assert abs(post.log_likelihood - loglik) < 0.1
    assert p < 0.5 * r   # the filter really converged well below the GPS variance
