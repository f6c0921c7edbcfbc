"""Online estimation of the model mismatch (terrain_following.filter): the augmented particle
filter recovers known constant biases injected into a simulated plant, and estimates ~0 without.

The simulated plant is the planner's own model with the injected parameters (so the innovation
scales can be small: the test's, not the shipped ones, which also cover the stock f16's
unmodelled dynamics), flown with gentle control excitation for 40 control intervals (12.8 s).
Tolerances: several times the errors measured (axial < 0.001 ft/s^2, lift 0.035 ft/s^2, pitch
0.004 rad/s^2 after 40 intervals); the lift bias and its slope in alpha are confounded on a
straight flight (their posterior sds stay ~1/4 of the prior's), which the sd check allows.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.core.filter import ParticleFilter
from ppc_flight.terrain_following.config import InnovationScales
from ppc_flight.terrain_following.filter import (OptimalProposal, ReplicateSource, TFFilter,
                                                 mismatch_moments, state_space)
from ppc_flight.terrain_following.state import MISMATCH, MISMATCH_NAMES, NAV
from f16_tf_cases import flat_terrain, small_config, straight_problem

#: tolerances on (axial ft/s^2, lift ft/s^2, pitch rad/s^2) after 40 intervals
TOLERANCE = np.array([0.1, 0.3, 0.01])
#: the injected parameters: axial and lift specific-force biases, pitching-acceleration bias
INJECTED = [MISMATCH_NAMES.index(n) for n in ("axial_accel_fps2", "lift_accel_fps2",
                                               "pitch_accel_radps2")]
BIASES = np.array(INJECTED)


def _filtered(true_biases, seed=0, n_particles=50, steps=40):
    cfg = small_config()
    cfg = replace(cfg, mismatch=replace(cfg.mismatch, innovation=InnovationScales(
        vt_fps=0.1, alpha_deg=0.02, beta_deg=0.02, p_dps=0.2, q_dps=0.1, r_dps=0.05)))
    problem, x0, u_trim = straight_problem(cfg, flat_terrain())
    rng_sim, rng_pf = np.random.default_rng(seed), np.random.default_rng(seed + 100)
    x = x0.copy()
    x[MISMATCH[BIASES]] = true_biases

    def observe(x):
        y = x.copy()
        y[NAV] += math.sqrt(cfg.model.gps_noise_var_ft2) * rng_sim.standard_normal(3)
        y[MISMATCH] = np.nan                      # not observed
        return y

    y = observe(x)
    model = state_space(problem, y, "f16sl")
    pf = TFFilter(ParticleFilter(model, n_particles, proposal=OptimalProposal(model)))
    post = pf.initialise(y, rng_pf)
    for k in range(steps):
        u = u_trim.copy()
        u[sl.THROTTLE] = min(1.0, u[sl.THROTTLE] + 0.1 * math.sin(0.3 * k))
        u[sl.ELEVATOR] += 0.5 * math.sin(0.9 * k)
        u[sl.AILERON] += 2.0 * math.sin(0.7 * k)
        u[sl.RUDDER] += 3.0 * math.sin(0.45 * k + 1.0)
        x = problem.predict(x[None], u, per_row=True)[0]
        x[NAV] += math.sqrt(cfg.model.position_noise_var_ft2) * rng_sim.standard_normal(3)
        prev, y = post, observe(x)
        post = pf.update(post, u, y, rng_pf)
    return model, prev, post, u, y


@pytest.mark.parametrize("biases", [(0.5, 3.0, -0.1), (0.0, 0.0, 0.0)], ids=["biased", "unbiased"])
def test_filter_recovers_injected_biases(biases):
    model, _, post, _, _ = _filtered(np.array(biases))
    mean, sd = mismatch_moments(post)
    err = np.abs(mean[BIASES] - np.array(biases))
    assert np.all(err < TOLERANCE), (mean, sd)
    prior_sd = np.array([p.prior_sd for p in model.problem.config.mismatch.parameters()])
    assert np.all(sd[BIASES] < prior_sd[BIASES] / 3)    # and it knows it


def test_structure_replicates_plan_with_the_posterior_mean_and_general_ones_sample():
    model, prev, post, u, y = _filtered(np.array([0.5, 3.0, -0.1]), steps=12)
    start, predictive = ReplicateSource(model)(prev, post, u, y)
    mean = mismatch_moments(post)[0]
    draws = predictive.sample(64, np.random.default_rng(1))
    assert model.shared_mismatch
    np.testing.assert_array_equal(start.particles[:, MISMATCH], np.tile(mean, (post.particles.shape[0], 1)))
    np.testing.assert_array_equal(draws[:, MISMATCH], np.tile(mean, (64, 1)))
    general = replace(model, problem=_general(model.problem))
    start, predictive = ReplicateSource(general)(prev, post, u, y)
    np.testing.assert_array_equal(start.particles, post.particles)
    draws = predictive.sample(4000, np.random.default_rng(1))
    _, sd = mismatch_moments(post)
    # the predictive's spread is the posterior's (k-1) plus one random-walk step
    assert np.all(draws[:, MISMATCH].std(axis=0) > 0.0)
    np.testing.assert_allclose(draws[:, MISMATCH].mean(axis=0), prev.weights @ prev.particles[:, MISMATCH],
                               atol=3 * float(np.max(sd)) + 1e-3)


def _general(problem):
    from ppc_flight.terrain_following.problem import TerrainFollowingProblem
    cfg = replace(problem.config, model=replace(problem.config.model, replicates="general"))
    params = problem.params._replace(rollout=problem.params.rollout._replace(structure=False))
    return TerrainFollowingProblem(cfg, params)
