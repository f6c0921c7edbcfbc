"""Structure-exploiting vs general replicate evaluation, the rollout memo, in-process vs pool."""

import copy
from dataclasses import replace

import numpy as np
import pytest

from ppc_flight.core.evaluators import InProcessEvaluator, PoolEvaluator
from ppc_flight.core.model import log_reward
from ppc_flight.core.filter import ParticleFilter, PriorMixture
from ppc_flight.core.planner import Replicates
from ppc_flight.core.same import SamePlanner
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.terrain_following.filter import OptimalProposal, state_space
from ppc_flight.terrain_following.rollout import rollout
from ppc_flight.terrain_following.state import NAV
from f16_tf_cases import hill_terrain, small_config, straight_problem


def _batch(x0, u_trim, n, rng, horizon):
    """Replicates sharing the non-navigation states, spread in position; a manoeuvring u."""
    x = np.tile(x0, (n, 1))
    x[:, NAV] += rng.normal(0.0, 3.0, (n, 3))
    v = rng.normal(0.0, 1.0, (n, horizon, 3))
    u = np.tile(u_trim, (horizon, 1))
    u[:, sl.ELEVATOR] += np.linspace(-2.0, 1.0, horizon)
    u[:, sl.AILERON] += np.linspace(1.0, -1.0, horizon)
    u[:, sl.THROTTLE] = 0.6
    return x, v, u


def _problems(**model):
    cfg = small_config(**model)
    terrain = hill_terrain()
    out = {}
    for rep in ("structure", "general"):
        c = replace(cfg, model=replace(cfg.model, replicates=rep))
        out[rep] = straight_problem(c, terrain, alt_m=150.0)
    return out


def test_structure_equals_general_with_frozen_atmosphere():
    probs = _problems(atmosphere="frozen")
    ps, x0, u_trim = probs["structure"]
    pg = probs["general"][0]
    x, v, u = _batch(x0, u_trim, 12, np.random.default_rng(1), ps.horizon)
    ls, lg = log_reward(ps, x, v, u), log_reward(pg, x, v, u)
    assert np.all(np.isfinite(ls)) and np.ptp(ls) > 1.0      # the rows really differ
    np.testing.assert_allclose(ls, lg, rtol=1e-9, atol=1e-9)
    # the one-interval transition too
    np.testing.assert_allclose(ps.predict(x, u[0]), pg.predict(x, u[0]), rtol=1e-11, atol=1e-8)


def test_structure_with_live_atmosphere_is_close_but_not_equal():
    probs = _problems(atmosphere="live")
    ps, x0, u_trim = probs["structure"]
    pg = probs["general"][0]
    x, v, u = _batch(x0, u_trim, 12, np.random.default_rng(1), ps.horizon)
    ls, lg = log_reward(ps, x, v, u), log_reward(pg, x, v, u)
    assert not np.allclose(ls, lg, rtol=1e-9, atol=0.0)       # atmosphere along the nominal
    np.testing.assert_allclose(ls, lg, rtol=2e-2, atol=0.05)


def _leaves(tree):
    """The arrays and scalars of nested named tuples, flattened."""
    return [a for t in tree for a in (_leaves(t) if isinstance(t, tuple) else [t])]


def test_memo_hit_equals_fresh_computation_and_params_stay_unwritten():
    ps, x0, u_trim = _problems()["structure"]
    rng = np.random.default_rng(2)
    x, v, u = _batch(x0, u_trim, 6, rng, ps.horizon)
    u2 = u.copy()
    u2[3, sl.RUDDER] += 0.5
    before = copy.deepcopy(ps.params)
    memo = ps.new_memo()
    first = log_reward(ps, x, v, u, memo)
    log_reward(ps, x, v, u2, memo)               # fills the second memo slot
    again = log_reward(ps, x, v, u, memo)        # a hit
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(log_reward(ps, x, v, u2), log_reward(ps, x, v, u2, memo))
    for a, b in zip(_leaves(before), _leaves(ps.params), strict=True):
        np.testing.assert_array_equal(a, b)
    # the hit really reads the memo: a marked slot shows in the result
    slot = int(np.flatnonzero((memo.u == u).all(axis=(1, 2)))[0])
    memo.shared[slot] += 1.0
    np.testing.assert_allclose(log_reward(ps, x, v, u, memo), first - 1.0, rtol=1e-12)


def _plan(problem, x0, u_trim, evaluator, seed):
    model = state_space(problem, x0, "f16sl", 6.0)
    pf = ParticleFilter(model, 20, proposal=OptimalProposal(model))
    rng = np.random.default_rng(seed)
    post = pf.initialise(x0, rng)
    rho = problem.config.planner.first_schedule.rho_sequence(150)
    planner = SamePlanner(problem, model, problem.config.planner.same, evaluator, rho)
    u_init = np.tile(u_trim, (problem.horizon, 1))
    return planner.run(u_init, Replicates(post, PriorMixture(model)), x0, rng)


@pytest.mark.slow
@pytest.mark.parametrize("rep", ["structure", "general"])
def test_inprocess_and_pool_plans_agree(rep):
    problem, x0, u_trim = _problems()[rep]
    a, da = _plan(problem, x0, u_trim, InProcessEvaluator(problem), 5)
    with PoolEvaluator(problem, 2, 8) as pool:
        b, db = _plan(problem, x0, u_trim, pool, 5)
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.log_reward, b.log_reward)
    np.testing.assert_array_equal(da.accepted_control, db.accepted_control)
    assert 0.0 < da.acceptance_control < 1.0


@pytest.mark.parametrize("first_changed", [0, 1, 7, 15])
def test_prefix_reuse_returns_the_numbers_of_a_fresh_rollout(first_changed):
    """A rollout under u' that agrees with a memo's u on the intervals before ``first_changed``
    continues from the stored state: exactly the numbers of a fresh computation, and the stored
    state is really what it continues from."""
    ps, x0, u_trim = _problems()["structure"]
    x, v, u = _batch(x0, u_trim, 6, np.random.default_rng(3), ps.horizon)
    u2 = u.copy()
    u2[first_changed:, sl.ELEVATOR] += 0.7
    u2[first_changed:, sl.THROTTLE] = 0.4
    fresh = log_reward(ps, x, v, u2)
    memo = ps.new_memo()
    log_reward(ps, x, v, u, memo)
    np.testing.assert_array_equal(log_reward(ps, x, v, u2, memo), fresh)
    if first_changed > 0:
        memo = ps.new_memo()
        log_reward(ps, x, v, u, memo)
        slot = int(np.flatnonzero((memo.u == u).all(axis=(1, 2)))[0])
        memo.states[slot, first_changed - 1, sl.VT] += 1.0      # a marked stored state shows
        assert not np.array_equal(log_reward(ps, x, v, u2, memo), fresh)


def test_plans_with_and_without_prefix_reuse_are_identical():
    problems = {}
    for reuse in (True, False):
        cfg = small_config(estimate_mismatch=False, reuse_prefix=reuse)
        problems[reuse] = straight_problem(cfg, hill_terrain(), alt_m=150.0)
    plans = {reuse: _plan(p, x0, u_trim, InProcessEvaluator(p), 7)
             for reuse, (p, x0, u_trim) in problems.items()}
    (a, da), (b, db) = plans[True], plans[False]
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.log_reward, b.log_reward)
    np.testing.assert_array_equal(da.log_reward_chain, db.log_reward_chain)
    np.testing.assert_array_equal(da.accepted_control, db.accepted_control)


def test_rk4_at_0_04_s_stays_close_to_0_02_s_on_a_fixed_horizon_problem():
    """The cheaper integration step (model.dt_s = 0.04, 8 RK4 steps per interval) changes the
    arithmetic: on a fixed, hard manoeuvring problem (log-rewards ~ -2e4) its horizon log-reward
    stays within 2 % of the 0.02 s model's (measured: 0.76 %); on a planned Jacksboro horizon
    experiments/bench_f16_planner.py measures 0.09 mean, 0.76 max absolute error on log-rewards
    ~ -20."""
    fine, x0, u_trim = _problems(far_dt_s=0.0)["structure"]
    coarse = straight_problem(small_config(dt_s=0.04), hill_terrain(), alt_m=150.0)[0]
    x, v, u = _batch(x0, u_trim, 16, np.random.default_rng(5), fine.horizon)
    lf, lc = log_reward(fine, x, v, u), log_reward(coarse, x, v, u)
    assert np.all(np.isfinite(lf)) and np.ptp(lf) > 1.0
    assert not np.array_equal(lf, lc)
    np.testing.assert_allclose(lc, lf, rtol=0.02)


def test_far_intervals_take_their_own_step_continued_from_the_fine_ones():
    """``model.far_dt_s``: the intervals before ``far_from`` are, bit for bit, the fine (dt_s
    throughout, ``far_dt_s = 0``) rollout's; those from ``far_from`` on are a far_dt_s rollout continued from the fine states
    and actuator positions there (its own RK4 step and actuator constants).  far_dt_s = dt_s
    changes no number."""
    fine, x0, u_trim = _problems(far_dt_s=0.0)["structure"]
    mixed = straight_problem(small_config(far_dt_s=0.04, far_from=5), hill_terrain(), alt_m=150.0)[0]
    coarse = straight_problem(small_config(dt_s=0.04), hill_terrain(), alt_m=150.0)[0]
    same = straight_problem(small_config(far_dt_s=0.02, far_from=5), hill_terrain(), alt_m=150.0)[0]
    u = _batch(x0, u_trim, 1, np.random.default_rng(2), fine.horizon)[2]
    n, v0 = fine.horizon, np.zeros((fine.horizon, 3))

    def run(problem, states=None, positions=None, start=0):
        states = np.zeros((n, sl.NX)) if states is None else states.copy()
        positions = np.zeros((n, sl.NU)) if positions is None else positions.copy()
        nz, surfaces = np.zeros(n), np.zeros(3)
        rollout(x0, v0, False, u, problem.params.rollout, states, nz, surfaces, positions,
                    start)
        return states, positions

    fine_states, fine_positions = run(fine)
    mixed_states, mixed_positions = run(mixed)
    np.testing.assert_array_equal(mixed_states[:5], fine_states[:5])
    continued_states, continued_positions = run(coarse, fine_states, fine_positions, start=5)
    np.testing.assert_array_equal(mixed_states, continued_states)
    np.testing.assert_array_equal(mixed_positions, continued_positions)
    assert not np.array_equal(mixed_states[5:], fine_states[5:])
    np.testing.assert_array_equal(run(same)[0], fine_states)
    x, v, u = _batch(x0, u_trim, 16, np.random.default_rng(5), fine.horizon)
    np.testing.assert_array_equal(log_reward(same, x, v, u), log_reward(fine, x, v, u))


def test_far_intervals_at_0_04_s_stay_close_to_0_02_s_on_a_fixed_horizon_problem():
    """The far-interval step changes the arithmetic of the far part of the horizon only: on the
    fixed manoeuvring problem of the test above (log-rewards ~ -2e4) the horizon log-reward with
    the last 4 of 16 intervals at 0.04 s stays within 0.05 % of the 0.02 s model's (measured:
    0.005 %; RK4 at 0.04 s throughout: 0.76 %)."""
    fine, x0, u_trim = _problems(far_dt_s=0.0)["structure"]
    far = straight_problem(small_config(far_dt_s=0.04, far_from=12), hill_terrain(), alt_m=150.0)[0]
    coarse = straight_problem(small_config(dt_s=0.04), hill_terrain(), alt_m=150.0)[0]
    x, v, u = _batch(x0, u_trim, 16, np.random.default_rng(5), fine.horizon)
    lf, lfar, lc = (log_reward(p, x, v, u) for p in (fine, far, coarse))
    assert not np.array_equal(lf, lfar)
    np.testing.assert_allclose(lfar, lf, rtol=5e-4)
    assert np.max(np.abs(lfar - lf)) < np.max(np.abs(lc - lf))
