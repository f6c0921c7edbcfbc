"""Helper threads: the task board's protocol, the atomics under two threads, an
anticipated rollout equal to a fresh one (whole, continued from the rest, resumed after a pause),
and plans bit-identical with 0, 1 and 2 helper threads."""

import threading

import numpy as np
import pytest
from numba import njit

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.core import taskboard as tb
from ppc_flight.core.evaluators import InProcessEvaluator
from ppc_flight.core.filter import ParticleFilter, PriorMixture
from ppc_flight.core.model import log_reward
from ppc_flight.core.planner import Replicates
from ppc_flight.core.same import SamePlanner
from ppc_flight.core.same_kernels import AcceptanceBound, _accept
from ppc_flight.errors import ConfigError
from ppc_flight.terrain_following import anticipation as tfa
from ppc_flight.terrain_following.rollout import rollout_intervals, shared_states
from ppc_flight.terrain_following.filter import OptimalProposal, state_space
from ppc_flight.terrain_following.state import NAV
from ppc_flight.util.atomics import atomic_cas, atomic_load
from f16_tf_cases import hill_terrain, small_config, straight_problem


#: a bound under which no move is rejected early (log u = -inf)
NEVER_REJECTS = AcceptanceBound(1.0, -np.inf, 0.0)


@njit(nogil=True)
def _count_up(counter, n):
    """``n`` compare-and-swap increments of ``counter[0]``."""
    for _ in range(n):
        while True:
            c = atomic_load(counter, 0)
            if atomic_cas(counter, 0, c, c + 1):
                break


def test_compare_and_swap_increments_from_two_threads_are_never_lost():
    counter = np.zeros(1, dtype=np.int64)
    _count_up(counter, 1)
    counter[0] = 0
    threads = [threading.Thread(target=_count_up, args=(counter, 200_000)) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert counter[0] == 400_000


def test_board_protocol():
    board = tb.new_board(3)
    for t in (2, 0, 1):
        tb.publish(board, t)
    assert list(board.status) == [tb.OPEN] * 3
    assert tb.claim_next(board, tb.HELPER) == 2            # the earliest published first
    assert tb.claim_next(board, tb.MAIN) == 0
    assert not tb.claim(board, 2, tb.MAIN)                 # taken
    tb.withdraw(board, 2)                                  # a helper's task: asked back
    assert tb.cancelled(board, 2)
    tb.finish(board, 2, tb.HELPER)                         # completed too late: dropped
    assert tb.status_of(board, 2) == tb.EMPTY
    tb.release(board, 0, tb.MAIN, True)                    # paused: open again, same order
    assert tb.status_of(board, 0) == tb.OPEN and tb.claim_next(board, tb.HELPER) == 0
    tb.finish(board, 0, tb.HELPER)
    assert tb.status_of(board, 0) == tb.DONE
    tb.withdraw(board, 0)
    tb.withdraw(board, 1)
    assert list(board.status) == [tb.EMPTY] * 3 and tb.empty_slot(board) == 0


def _rest_and_guesses(seed=3):
    ps, x0, u_trim = straight_problem(small_config(), hill_terrain(), alt_m=150.0)
    rng = np.random.default_rng(seed)
    x = np.tile(x0, (5, 1))
    x[:, NAV] += rng.normal(0.0, 3.0, (5, 3))
    v = rng.normal(0.0, 1.0, (5, ps.horizon, 3))
    u = np.tile(u_trim, (ps.horizon, 1))
    guesses = np.repeat(u[None], 3, axis=0)
    for k, first in enumerate((0, 9, 4)):                  # proposals changing from `first` on
        guesses[k, first:, sl.ELEVATOR] += 0.4 * (k + 1)
        guesses[k, first:, sl.THROTTLE] = 0.3 + 0.1 * k
    return ps, x, v, u, guesses


def test_anticipated_rollouts_are_the_numbers_of_fresh_ones_and_are_used():
    ps, x, v, u, guesses = _rest_and_guesses()
    memo = ps.new_memo()
    log_reward(ps, x, v, u, memo)                          # the rest's rollout is in the memo
    tfa.tf_anticipate(x, v, u, guesses, 3, NEVER_REJECTS, ps.params, memo)
    a = memo.anticipated
    posted = [t for t in range(tb.TASKS) if a.board.status[t] == tb.OPEN]
    assert len(posted) == 2                                # the later guesses; the first is now's
    assert sorted(a.prefix[posted].tolist()) == [4, 9]     # continued from the rest
    for k in (1, 2):
        t = tfa.find_task(a, shared_states(x[0]), guesses[k])
        assert tb.claim(a.board, t, tb.HELPER)
        assert tfa.advance_task(t, ps.params, a, tb.HELPER, -1) == tfa.COMPLETED
        tb.finish(a.board, t, tb.HELPER)
    fresh = [log_reward(ps, x, v, g) for g in guesses]
    np.testing.assert_array_equal(log_reward(ps, x, v, guesses[1], memo), fresh[1])
    # a finished task is what the kernel returns: a marked one shows
    t = tfa.find_task(a, shared_states(x[0]), guesses[2])
    a.shared[t] += 1.0
    np.testing.assert_allclose(log_reward(ps, x, v, guesses[2], memo), fresh[2] - 1.0, rtol=1e-12)


@pytest.mark.slow
def test_early_rejection_decides_every_move_as_the_whole_evaluation_does():
    """The bound handed over with the next evaluation: where the kernel stops the rollout early
    (-inf), the move is rejected by the full log-rewards too; elsewhere they are the full ones.
    Thresholds are spread around the proposal's own value (up to 90 % of its cost beyond it),
    so both outcomes occur."""
    ps, x, v, u, guesses = _rest_and_guesses(seed=6)
    rest = log_reward(ps, x, v, u)
    lr_sum = float(np.sum(rest))
    stopped = 0
    for k in range(3):
        full = log_reward(ps, x, v, guesses[k])
        log_a = np.sum(full) - lr_sum
        offsets = np.concatenate([[-5.0, -0.1, 0.0, 0.1, 5.0],
                                  abs(np.sum(full)) * np.array([0.05, 0.3, 0.6, 0.9])])
        for log_u in log_a + offsets:
            memo = ps.new_memo()
            log_reward(ps, x, v, u, memo)
            tfa.tf_anticipate(x, v, u, guesses[k:k + 1], 1, AcceptanceBound(1.0, log_u, lr_sum),
                              ps.params, memo)
            got = log_reward(ps, x, v, guesses[k], memo)
            if np.all(got == -np.inf):
                stopped += 1
            else:
                np.testing.assert_array_equal(got, full)
            assert _accept(log_u, np.sum(got) - lr_sum) == _accept(log_u, np.sum(full) - lr_sum)
            np.testing.assert_array_equal(log_reward(ps, x, v, guesses[k], memo), full)  # used once
    assert stopped >= 3


@pytest.mark.parametrize("paused_at", [5, 12])
def test_a_paused_task_resumed_by_another_claimant_gives_the_fresh_numbers(paused_at):
    ps, x, v, u, guesses = _rest_and_guesses(seed=4)
    memo = ps.new_memo()
    log_reward(ps, x, v, u, memo)
    tfa.tf_anticipate(x, v, u, guesses, 3, NEVER_REJECTS, ps.params, memo)
    a = memo.anticipated
    t = tfa.find_task(a, shared_states(x[0]), guesses[2])
    nz = a.nz[t]
    for i in range(a.progress[t], paused_at):              # a first claimant's intervals
        rollout_intervals(a.key[t], np.zeros((ps.horizon, 3)), False, a.control[t],
                              ps.params.rollout, a.states[t], nz, np.empty(3), a.positions[t],
                              i, i + 1)
    a.progress[t] = paused_at
    assert tb.claim(a.board, t, tb.MAIN)
    assert tfa.advance_task(t, ps.params, a, tb.MAIN, -1) == tfa.COMPLETED
    tb.finish(a.board, t, tb.MAIN)
    np.testing.assert_array_equal(log_reward(ps, x, v, guesses[2], memo),
                                  log_reward(ps, x, v, guesses[2]))


def _plan(problem, x0, u_trim, evaluator, seed, iterations=400):
    model = state_space(problem, x0, "f16sl", 6.0)
    pf = ParticleFilter(model, 20, proposal=OptimalProposal(model))
    rng = np.random.default_rng(seed)
    post = pf.initialise(x0, rng)
    rho = problem.config.planner.later_schedule.rho_sequence(iterations)
    planner = SamePlanner(problem, model, problem.config.planner.same, evaluator, rho)
    return planner.run(np.tile(u_trim, (problem.horizon, 1)), Replicates(post, PriorMixture(model)),
                       x0, rng)


@pytest.mark.parametrize("model", [{"reuse_prefix": True}, {"reuse_prefix": False},
                                   {"reuse_prefix": True, "far_dt_s": 0.04, "far_from": 10}])
@pytest.mark.slow
def test_plans_are_bit_identical_with_0_1_and_2_helper_threads(model):
    problem, x0, u_trim = straight_problem(small_config(estimate_mismatch=False, **model),
                                           hill_terrain(), alt_m=150.0)
    plans, boards = {}, {}
    for helpers in (0, 1, 2):
        evaluator = InProcessEvaluator(problem, helpers)
        assert evaluator.anticipation_depth == (tb.TASKS if helpers else 0)
        plans[helpers] = _plan(problem, x0, u_trim, evaluator, 8)
        boards[helpers] = evaluator._memo.anticipated.board
    (a, da) = plans[0]
    assert 0.1 < da.acceptance_control < 0.9
    assert boards[0].flags[tb.NEXT_ORDER] == 0             # no helper: nothing anticipated
    for helpers in (1, 2):
        b, db = plans[helpers]
        assert boards[helpers].flags[tb.NEXT_ORDER] > 100  # tasks were posted and computed
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.x0, b.x0)
        np.testing.assert_array_equal(a.log_reward, b.log_reward)
        np.testing.assert_array_equal(da.log_reward_chain, db.log_reward_chain)
        np.testing.assert_array_equal(da.log_reward_proposed, db.log_reward_proposed)
        np.testing.assert_array_equal(da.accepted_control, db.accepted_control)
        np.testing.assert_array_equal(da.accepted_state, db.accepted_state)


def test_general_path_offers_no_helpers_and_counts_are_bounded():
    problem = straight_problem(small_config(replicates="general"), hill_terrain(), alt_m=150.0)[0]
    assert problem.anticipation() is None
    assert InProcessEvaluator(problem, 2).helper_threads == 0
    with pytest.raises(ConfigError, match="helper_threads = 9 is out of range"):
        InProcessEvaluator(problem, 9)
