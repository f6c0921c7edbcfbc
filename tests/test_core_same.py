"""The SAME planner: closed-form marginal MAP, invariance of Algorithms 2 and 3 (compiled block
runner driven one iteration at a time), log-domain robustness, and bit-identical evaluators."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from linear_problem import (LAM, M_PRED, S_PRED, SV, A, Gaussian1D, LinearHorizon, LinearModel,
                            Q, linear_kernel, marginal_map, posterior_of_x)
from ppc_flight.core import (FilterState, InProcessEvaluator, Replicates, SameConfig, SamePlanner,
                             StepSchedule)
from ppc_flight.core.same import HALF_NORMAL_FACE_RATIO, mean_at_faces, smoothed_normals
from ppc_flight.errors import ConfigError
from ppc_flight.core.model import no_anticipation, no_memo
from ppc_flight.core.same_kernels import (Chain, ControlWalk, Draws, Scratch, Trace, _guess_next,
                                          run_block)

Y = np.array([1.2])


def _posterior_particles(rng, n=4000):
    x = M_PRED + S_PRED * rng.standard_normal((n, 1))
    w = np.exp(LinearModel().log_likelihood(Y, x))
    return FilterState(x, w / w.sum(), 0.0, 0.0)


@pytest.mark.parametrize("sampler,proposal,scaling,step,estimate,smoothing", [
    ("paper", "all", "constant", 0.05, "last", 1),
    ("tempered", "block", "inv_sqrt_rho", 1.0, "final_mean", 1),
    ("paper", "mixed", "constant", 0.05, "final_mean", 1),
    ("paper", "all", "constant", 0.05, "final_mean", 2)])
def test_same_recovers_the_closed_form_marginal_map(sampler, proposal, scaling, step, estimate,
                                                    smoothing):
    rng = np.random.default_rng(0)
    problem = LinearHorizon()
    u_star, u_det = marginal_map(Y[0]), marginal_map(Y[0], noise=False)
    gap = np.max(np.abs(u_star - u_det))
    assert gap > 0.1  # the disturbances change the optimum: a real test of the marginal
    cfg = SameConfig(sampler=sampler, proposal=proposal, step_scaling=scaling, step_size=(step,),
                     estimate=estimate, proposal_smoothing=smoothing)
    rho = StepSchedule(hold=2000, every=20, rho_max=1000).rho_sequence(20000)
    planner = SamePlanner(problem, LinearModel(), cfg, InProcessEvaluator(problem), rho)
    replicates = Replicates(_posterior_particles(rng), Gaussian1D(M_PRED, S_PRED))
    state, diag = planner.run(np.zeros((3, 1)), replicates, Y, rng)
    assert np.max(np.abs(state.u[:, 0] - u_star)) < 0.25 * gap
    assert diag.acceptance_control > 0.02
    assert state.x0.shape == (901, 1) and np.all(np.isfinite(state.log_reward))


def test_smoothed_increments_have_the_moving_average_covariance():
    """Window 3 along a horizon of 5, two components: unit variances, correlation (3 - |d|) / 3
    between intervals d apart, none between components."""
    eps = smoothed_normals(np.random.default_rng(4), (40000, 5, 2), 3)
    cov = np.cov(eps.reshape(40000, 10).T)
    d = np.abs(np.subtract.outer(np.arange(5), np.arange(5)))
    exact = np.kron(np.maximum(0, 3 - d) / 3, np.eye(2))
    assert np.max(np.abs(cov - exact)) < 0.03


def test_smoothing_with_reflection_at_the_box_is_refused():
    with pytest.raises(ConfigError, match="proposal_smoothing = 4 needs control_box = 'reject'"):
        SameConfig(proposal_smoothing=4, control_box="reflect")


def _single_chain(horizon, rho, u0, x0, v0, p):
    """A :class:`Chain` of one chain (K = 1) with ``rho`` replicates in place."""
    lr = np.empty((1, rho))
    linear_kernel(x0, v0, u0, p, no_memo(), lr[0])
    ll = LinearModel().log_likelihood(Y, x0)[None].copy()
    return Chain(u0[None].copy(), x0[None].copy(), v0[None].copy(), lr, ll,
                 np.array([rho], dtype=np.int64), np.ones(1), np.zeros_like(u0), np.zeros_like(u0))


def _iterate(chain, rng, n_iter, proposal_x, proposal_ll, u_low, u_high, step, p, reflect=False,
             average=False):
    """Drive the compiled ``run_block`` one iteration per call (each flagged ``average``: added to
    the chain's sums); yields the chain state."""
    rho, n = int(chain.rho_cur[0]), chain.u.shape[1]
    walk = ControlWalk(step, u_low, u_high, reflect, False)
    trace = Trace.zeros(1)
    scratch = Scratch.allocate(rho, n, 1, 1, 1)
    for _ in range(n_iter):
        px = proposal_x(rng, rho)[None]
        pv = SV * rng.standard_normal((1, rho, n, 1))
        pll = proposal_ll(px[0])[None]
        draws = Draws(np.array([rho]), np.zeros(1, dtype=np.int64), np.full(1, average),
                      chain.x0, chain.v, chain.ll, px, pv, pll, np.log(rng.random((1, rho))),
                      rng.standard_normal((1, 1, n, 1)), np.log(rng.random((1, 1))),
                      np.zeros(1, dtype=np.int64), np.zeros(1))
        run_block(linear_kernel, no_anticipation, p, no_memo(), walk, chain, draws, trace, scratch)
        yield chain.u[0].copy(), chain.x0[0].copy(), chain.v[0].copy()


def test_algorithm2_state_sampler_leaves_its_target_invariant():
    """N = 1, u = 0 held (zero-width box): the replicate must sample
    p(x, v | u, y) ∝ exp(-Q (A x + v)^2) p(y | x) p_pred(x) p(v), a known bivariate Gaussian."""
    rng = np.random.default_rng(1)
    p = np.array([A, Q, LAM])
    chain = _single_chain(1, 1, np.zeros((1, 1)), np.array([[M_PRED]]), np.zeros((1, 1, 1)), p)
    samples = [x0[0, 0] for _, x0, _ in _iterate(
        chain, rng, 30000, lambda r, n: M_PRED + S_PRED * r.standard_normal((n, 1)),
        lambda x: LinearModel().log_likelihood(Y, x), np.zeros(1), np.zeros(1), np.ones(1), p)]
    m_x, s2_x = posterior_of_x(Y[0])
    prec = np.diag([1 / s2_x, 1 / SV ** 2]) + 2 * Q * np.outer([A, 1.0], [A, 1.0])
    cov = np.linalg.inv(prec)
    mean = cov @ np.array([m_x / s2_x, 0.0])
    x = np.array(samples[1000:])
    assert abs(x.mean() - mean[0]) < 0.02
    assert abs(x.var() / cov[0, 0] - 1) < 0.08
    assert stats.kstest(x[::10], stats.norm(mean[0], np.sqrt(cov[0, 0])).cdf).pvalue > 1e-3


def _three_fixed_replicates():
    """N = 1 with three fixed replicates: the kernel's parameters ``p``, the replicates ``x0``,
    ``v0``, and the mean and sd of the control's target
    prod_j r(c_j, u) ∝ exp(-sum_j Q (b_j + u)^2 - rho LAM u^2), b_j = A x_j + v_j."""
    x0 = np.array([[0.3], [-0.5], [1.0]])
    v0 = np.array([[[0.2]], [[0.1]], [[-0.4]]])
    b = A * x0[:, 0] + v0[:, 0, 0]
    sd = np.sqrt(1 / (2 * (3 * Q + 3 * LAM)))
    mean = -Q * b.sum() / (3 * (Q + LAM))
    return np.array([A, Q, LAM]), x0, v0, mean, sd


def test_algorithm3_control_sampler_leaves_its_target_invariant():
    """N = 1, three fixed replicates (their proposals are impossible): u must sample
    prod_j r(c_j, u) ∝ exp(-sum_j Q (b_j + u)^2 - rho LAM u^2), b_j = A x_j + v_j."""
    rng = np.random.default_rng(2)
    p, x0, v0, mean, sd = _three_fixed_replicates()
    chain = _single_chain(1, 3, np.zeros((1, 1)), x0, v0, p)
    samples = [u[0, 0] for u, _, _ in _iterate(
        chain, rng, 30000, lambda r, n: np.zeros((n, 1)), lambda x: np.full(x.shape[0], -np.inf),
        np.full(1, -50.0), np.full(1, 50.0), np.full(1, 0.6), p)]
    var = sd ** 2
    u = np.array(samples[1000:])
    assert abs(u.mean() - mean) < 0.02
    assert abs(u.var() / var - 1) < 0.08
    assert stats.kstest(u[::10], stats.norm(mean, np.sqrt(var)).cdf).pvalue > 1e-3


@pytest.mark.parametrize("reflect", [True, False])
def test_control_walk_in_a_box_samples_the_truncated_target(reflect):
    """As above, with a control box cutting the Gaussian at mean - 0.5 sd and mean + 1.5 sd: the
    reflected walk and the rejecting (paper) walk must both sample the truncated normal."""
    rng = np.random.default_rng(3)
    p, x0, v0, mean, sd = _three_fixed_replicates()
    lo, hi = mean - 0.5 * sd, mean + 1.5 * sd
    chain = _single_chain(1, 3, np.full((1, 1), mean), x0, v0, p)
    samples = [u[0, 0] for u, _, _ in _iterate(
        chain, rng, 30000, lambda r, n: np.zeros((n, 1)), lambda x: np.full(x.shape[0], -np.inf),
        np.full(1, lo), np.full(1, hi), np.full(1, 1.5 * sd), p, reflect=reflect)]
    u = np.array(samples[1000:])
    assert u.min() >= lo and u.max() <= hi
    exact = stats.truncnorm(-0.5, 1.5, loc=mean, scale=sd)
    assert abs(u.mean() - exact.mean()) < 0.1 * sd
    assert stats.kstest(u[::10], exact.cdf).pvalue > 1e-3


@pytest.mark.parametrize("lo_sd,hi_sd,expected", [
    (-0.5, 1.5, "mean"),   # the mode inside, half a standard deviation from the lower face
    (0.5, 3.0, "low"),     # the mode below the lower face: the target truncated beyond its mode
    (-3.0, -0.3, "high"),  # the mode above the upper face
    (-0.6, 0.6, "mean")])  # spread over the whole box: both faces within reach, the mean kept
def test_the_chains_mean_moves_onto_a_face_exactly_where_the_truncated_mode_lies(lo_sd, hi_sd,
                                                                                  expected):
    """The control walk in a box samples the truncated target (test above); fed with its chain's
    sums, ``mean_at_faces`` returns the face that holds the truncated target's mode (or beyond
    which the mode lies), else the mean.  And the half-normal ratio is the boundary of that test
    (scipy's truncated normal, mode on the face)."""
    edge = stats.truncnorm(0.0, np.inf)
    assert edge.mean() / edge.std() == pytest.approx(HALF_NORMAL_FACE_RATIO, rel=1e-12)
    for inside in (0.05, 0.5):  # the ratio grows as the mode moves inside, shrinks beyond
        for a, above in ((-inside, True), (inside, False)):
            d = stats.truncnorm(a, 8.0)
            assert bool((d.mean() - a) / d.std() > HALF_NORMAL_FACE_RATIO) is above
    rng = np.random.default_rng(4)
    p, x0, v0, mode, sd = _three_fixed_replicates()
    lo, hi = np.full(1, mode + lo_sd * sd), np.full(1, mode + hi_sd * sd)
    chain = _single_chain(1, 3, np.full((1, 1), np.clip(mode, lo, hi)), x0, v0, p)
    samples = np.array([u[0, 0] for u, _, _ in _iterate(
        chain, rng, 20000, lambda r, n: np.zeros((n, 1)), lambda x: np.full(x.shape[0], -np.inf),
        lo, hi, np.full(1, 1.5 * sd), p, reflect=True, average=True)])
    n = samples.size
    assert chain.u_sum[0, 0] == pytest.approx(samples.sum(), rel=1e-12)
    assert chain.u_sq_sum[0, 0] == pytest.approx(np.sum(samples ** 2), rel=1e-12)
    mean = chain.u_sum / n
    estimate = mean_at_faces(mean, chain.u_sq_sum / n, lo, hi)
    want = {"mean": mean, "low": np.full((1, 1), lo[0]), "high": np.full((1, 1), hi[0])}[expected]
    np.testing.assert_array_equal(estimate, want)


def test_the_faces_estimate_is_the_plain_mean_where_no_control_is_near_a_face():
    """The same chain (same seed) with ``final_mean`` and ``final_mean_faces``: on the linear
    problem, whose optimum lies far inside the box, the two plans are identical."""
    problem = LinearHorizon()
    rho = StepSchedule(hold=200, every=20, rho_max=1000).rho_sequence(2000)
    plans = []
    for estimate in ("final_mean", "final_mean_faces"):
        rng = np.random.default_rng(5)
        planner = SamePlanner(problem, LinearModel(), SameConfig(estimate=estimate),
                              InProcessEvaluator(problem), rho)
        replicates = Replicates(_posterior_particles(rng), Gaussian1D(M_PRED, S_PRED))
        state, _ = planner.run(np.zeros((3, 1)), replicates, Y, rng)
        plans.append(state.u)
    np.testing.assert_array_equal(plans[0], plans[1])


def _acceptance_run(step, target, every=100, seed=7):
    problem = LinearHorizon()
    cfg = SameConfig(sampler="paper", proposal="all", step_scaling="constant", step_size=(step,),
                     target_acceptance=target, adapt_every=every)
    rho = np.full(4000, 5)
    rng = np.random.default_rng(seed)
    planner = SamePlanner(problem, LinearModel(), cfg, InProcessEvaluator(problem), rho)
    replicates = Replicates(_posterior_particles(rng), Gaussian1D(M_PRED, S_PRED))
    return planner.run(np.zeros((3, 1)), replicates, Y, rng)


@pytest.mark.parametrize("step", [0.002, 20.0])
def test_adaptive_steps_reach_the_target_acceptance_from_too_small_and_too_large(step):
    """A step 100x too small accepts nearly everything, one 100x too large nearly nothing; the
    Robbins-Monro scale moves either to the target acceptance (0.3) in the second half."""
    _, fixed = _acceptance_run(step, 0.0)
    _, adapted = _acceptance_run(step, 0.3)
    assert fixed.step_scale == 1.0
    fixed_rate = np.mean(fixed.accepted_control[2000:])
    assert (fixed_rate > 0.9) if step < 1 else (fixed_rate < 0.02)
    assert abs(np.mean(adapted.accepted_control[2000:]) - 0.3) < 0.08
    assert (adapted.step_scale > 10.0) if step < 1 else (adapted.step_scale < 0.1)


def test_adaptive_steps_repeat_for_a_seed_and_fixed_steps_are_untouched():
    a, da = _acceptance_run(0.2, 0.3, every=50)
    b, db = _acceptance_run(0.2, 0.3, every=50)
    np.testing.assert_array_equal(a.u, b.u)
    assert da.step_scale == db.step_scale != 1.0
    # fixed steps: blocks are not split at adapt_every, so the draws are those of before
    c, _ = _acceptance_run(0.2, 0.0, every=50)
    d, _ = _acceptance_run(0.2, 0.0, every=4000)
    np.testing.assert_array_equal(c.u, d.u)


def test_log_domain_rewards_far_below_exp_minus_700_still_move_the_chain(tiny_car):
    """rho = 40, N = 20, log-rewards around -1e7 per replicate: ratios stay finite, the chain moves."""
    from ppc_flight.carhill.problem import CarHorizon, CarModel
    cfg = replace(tiny_car, reward=replace(tiny_car.reward, goal=(60.0, 0.0), q=(100.0, 100.0),
                                           constraint="none"))
    problem, model = CarHorizon(cfg), CarModel(cfg)
    planner = SamePlanner(problem, model, replace(cfg.planner.same, sampler="paper"),
                          InProcessEvaluator(problem), np.full(300, 40))
    rng = np.random.default_rng(0)
    x = np.asarray(cfg.model.start)
    post = FilterState(model.sample_initial(20, rng), np.full(20, 0.05), 0.0, 20.0)
    from ppc_flight.core import PriorMixture
    state, diag = planner.run(np.zeros((20, 1)), Replicates(post, PriorMixture(model)),
                              model.observe(x, rng), rng)
    assert np.all(state.log_reward < -1e5) and np.all(np.isfinite(state.log_reward))
    assert 0 < diag.acceptance_control < 1
    assert np.all(np.isfinite(diag.log_reward_chain))
    assert diag.log_reward_chain[-1] > diag.log_reward_chain[0]  # it climbs towards the goal


def test_figure2_statistic_is_taken_under_the_control_after_the_move():
    """The paper's Figure-2 statistic: rho^-1 sum_j log r(c~(j), u^[l]) over the iteration's
    Algorithm-2 proposals, under the control *after* its Algorithm-3 move (accepted or not)."""
    rng = np.random.default_rng(5)
    p = np.array([A, Q, LAM])
    rho, n = 4, 3
    chain = _single_chain(n, rho, np.zeros((n, 1)), rng.standard_normal((rho, 1)),
                          SV * rng.standard_normal((rho, n, 1)), p)
    walk = ControlWalk(np.full(1, 0.4), np.full(1, -50.0), np.full(1, 50.0), False, True)
    trace, scratch = Trace.zeros(1), Scratch.allocate(rho, n, 1, 1, 1)
    moved = 0
    for _ in range(200):
        u_before = chain.u[0].copy()
        px = (M_PRED + S_PRED * rng.standard_normal((rho, 1)))[None]
        pv = SV * rng.standard_normal((1, rho, n, 1))
        draws = Draws(np.array([rho]), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.bool_),
                      chain.x0, chain.v, chain.ll, px, pv, LinearModel().log_likelihood(Y, px[0])[None],
                      np.log(rng.random((1, rho))), rng.standard_normal((1, 1, n, 1)),
                      np.log(rng.random((1, 1))), np.zeros(1, dtype=np.int64), np.zeros(1))
        run_block(linear_kernel, no_anticipation, p, no_memo(), walk, chain, draws, trace, scratch)
        expected = np.empty(rho)
        linear_kernel(px[0], pv[0], chain.u[0], p, no_memo(), expected)
        assert trace.proposed[0] == sum(expected.tolist()) / rho
        moved += bool(trace.accepted_control[0]) and not np.array_equal(u_before, chain.u[0])
    assert 20 < moved < 180       # both cases, moved and not, were exercised


def test_guesses_follow_the_likely_outcome_of_each_move():
    """The controls anticipated for the coming iterations: each from the previous guess where
    moves starting at its first changed interval were mostly accepted so far, else from the
    control before it; a proposal outside the box is never evaluated and not guessed."""
    n = 4
    walk = ControlWalk(np.full(1, 0.5), np.full(1, -3.0), np.full(1, 3.0), False, False)
    u = np.zeros((n, 1))
    firsts = [0, 3, 3, 2, 1, 2]
    eps = np.zeros((len(firsts), n, 1))
    for l, f in enumerate(firsts):
        eps[l, f:, 0] = 1.0 + 0.1 * l
    eps[4, 1:, 0] = 100.0                        # iteration 4 leaves the box: never evaluated
    tried = np.array([5, 5, 5, 4], dtype=np.int64)
    accepted = np.array([1, 0, 2, 3], dtype=np.int64)  # only moves from interval 3 mostly accepted
    guesses = np.empty((6, n, 1))
    count = _guess_next(u, eps, 0, walk, tried, accepted, guesses)
    g0 = u + 0.5 * eps[0]                        # from 0: likely rejected, the chain stays at u
    g1 = u + 0.5 * eps[1]                        # from 3: likely accepted
    g2 = g1 + 0.5 * eps[2]                       # from 3 again: likely accepted
    g3 = g2 + 0.5 * eps[3]                       # from 2 (2 of 5 accepted): likely rejected
    g5 = g2 + 0.5 * eps[5]
    assert count == 5
    for got, want in zip(guesses, (g0, g1, g2, g3, g5)):
        np.testing.assert_array_equal(got, want)
    assert _guess_next(u, eps, 4, walk, tried, accepted, guesses) == 1   # the block's end
    np.testing.assert_array_equal(guesses[0], u + 0.5 * eps[5])


def test_run_block_counts_the_control_moves_by_their_first_changed_interval():
    rng = np.random.default_rng(6)
    p = np.array([A, Q, LAM])
    rho, n, n_iter = 3, 3, 400
    chain = _single_chain(n, rho, np.zeros((n, 1)), rng.standard_normal((rho, 1)),
                          SV * rng.standard_normal((rho, n, 1)), p)
    walk = ControlWalk(np.full(1, 0.4), np.full(1, -0.6), np.full(1, 0.6), False, False)
    px = (M_PRED + S_PRED * rng.standard_normal((n_iter * rho, 1)))[None]
    eps = rng.standard_normal((1, n_iter, n, 1))
    first = rng.integers(0, n, n_iter)
    eps[0, np.arange(n) < first[:, None]] = 0.0
    pv = SV * rng.standard_normal((1, n_iter * rho, n, 1))
    pll = LinearModel().log_likelihood(Y, px[0])[None]
    draws = Draws(np.full(n_iter, rho), np.arange(n_iter) * rho, np.zeros(n_iter, dtype=np.bool_),
                  chain.x0, chain.v, chain.ll, px, pv, pll, np.log(rng.random((1, n_iter * rho))),
                  eps, np.log(rng.random((1, n_iter))), np.zeros(n_iter, dtype=np.int64),
                  np.zeros(n_iter))
    u_before = chain.u[0].copy()
    trace, scratch = Trace.zeros(n_iter), Scratch.allocate(rho, n, 1, 1, 1)
    run_block(linear_kernel, no_anticipation, p, no_memo(), walk, chain, draws, trace, scratch)
    # replay the chain's controls to find which proposals stayed inside the box
    inside = np.zeros(n_iter, dtype=bool)
    u = u_before
    for l in range(n_iter):
        proposal = u + 0.4 * eps[0, l]
        inside[l] = np.all(np.abs(proposal) <= 0.6)
        if trace.accepted_control[l]:
            u = proposal
    np.testing.assert_array_equal(u, chain.u[0])
    assert 50 < inside.sum() < n_iter and trace.accepted_control.sum() > 20
    np.testing.assert_array_equal(scratch.moves_tried, np.bincount(first[inside], minlength=n))
    np.testing.assert_array_equal(scratch.moves_accepted,
                                  np.bincount(first[trace.accepted_control], minlength=n))
