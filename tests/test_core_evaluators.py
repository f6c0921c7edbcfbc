"""Replicate evaluators: in-process and process pool (1 or 2 workers) give bit-identical chains;
the pool leaves no shared memory behind, ignores Ctrl-C in its workers and bounds its size."""

from __future__ import annotations

import os
from dataclasses import replace
import signal
from pathlib import Path

import numpy as np
import pytest

from ppc_flight.carhill.problem import CarHorizon, CarModel
from ppc_flight.core import (FilterState, InProcessEvaluator, PoolEvaluator, PriorMixture,
                             Replicates, SamePlanner, StepSchedule, log_reward)
from ppc_flight.errors import ConfigError


def _plan(cfg, evaluator, seed=5):
    model, problem = CarModel(cfg), CarHorizon(cfg)
    rng = np.random.default_rng(seed)
    post = FilterState(model.sample_initial(20, rng), np.full(20, 0.05), 0.0, 20.0)
    rho = StepSchedule(hold=50, every=40).rho_sequence(300)
    planner = SamePlanner(problem, model, cfg.planner.same, evaluator, rho)
    y = model.observe(np.array(cfg.model.start), rng)
    return planner.run(np.zeros((20, 1)), Replicates(post, PriorMixture(model)), y, rng)


def test_inprocess_and_pool_evaluators_are_bit_identical(tiny_car):
    problem = CarHorizon(tiny_car)
    ref_state, ref_diag = _plan(tiny_car, InProcessEvaluator(problem))
    # the tempered phase (hold 50, extended to temper_fraction of 300) and its swaps are exercised
    assert ref_diag.tempered_iterations == max(50, round(tiny_car.planner.same.temper_fraction * 300))
    assert ref_diag.accepted_swap.any()
    for workers in (1, 2):
        with PoolEvaluator(problem, workers, capacity=8) as pool:
            state, diag = _plan(tiny_car, pool)
        assert np.array_equal(state.u, ref_state.u)
        assert np.array_equal(state.x0, ref_state.x0)
        assert np.array_equal(state.log_reward, ref_state.log_reward)
        assert np.array_equal(diag.log_reward_proposed, ref_diag.log_reward_proposed)
        assert np.array_equal(diag.accepted_swap, ref_diag.accepted_swap)


@pytest.mark.parametrize("variant", ["penalty, reflection, Figure 2 after the move",
                                     "rejection at both boxes, all controls, constant step",
                                     "mixed proposals, Figure 2 before the move",
                                     "the later horizons' sampler: one chain"])
def test_batched_iterations_give_the_chains_of_one_evaluation_at_a_time(tiny_car, variant):
    """The in-process evaluator gathers every chain's evaluations of an iteration into one
    ``kernel_each`` call (``run_block_batched``): plans, replicates, log-rewards and every
    diagnostic are bit-identical to ``run_block``'s one call per set of replicates."""
    same = tiny_car.planner.same
    reward = tiny_car.reward
    if variant.startswith("rejection"):
        reward = replace(reward, constraint="reject")
        same = replace(same, proposal="all", control_box="reject", step_scaling="constant",
                       estimate="last", step_size=(1.5,))
    elif variant.startswith("mixed"):
        same = replace(same, proposal="mixed", step_scaling="constant",
                       figure2_statistic="previous")
    elif variant.startswith("the later"):
        same = tiny_car.planner.same_later
    cfg = replace(tiny_car, reward=reward, planner=replace(tiny_car.planner, same=same))
    problem = CarHorizon(cfg)
    batched = InProcessEvaluator(problem)
    assert batched.batches_iterations
    one_at_a_time = InProcessEvaluator(problem, batch_iterations=False)
    (a, da), (b, db) = _plan(cfg, batched), _plan(cfg, one_at_a_time)
    for field in ("u", "x0", "v", "log_reward", "log_lik"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    for field in ("log_reward_proposed", "log_reward_chain", "accepted_control",
                  "accepted_state", "accepted_swap"):
        assert np.array_equal(getattr(da, field), getattr(db, field), equal_nan=True), field
    # the second call (replicates replaced by Algorithm 2, re-evaluated under u') is exercised,
    # and control moves are both accepted and rejected
    assert da.accepted_state.any() and 0 < da.acceptance_control < 1
    assert (da.tempered_iterations > 0) == (same.sampler == "tempered")


def test_same_seed_same_plan_and_other_seed_other_plan(tiny_car):
    problem = CarHorizon(tiny_car)
    a, _ = _plan(tiny_car, InProcessEvaluator(problem), seed=1)
    b, _ = _plan(tiny_car, InProcessEvaluator(problem), seed=1)
    c, _ = _plan(tiny_car, InProcessEvaluator(problem), seed=2)
    assert np.array_equal(a.u, b.u)
    assert not np.array_equal(a.u, c.u)


def test_pool_unlinks_its_shared_memory_ignores_ctrl_c_and_closes_twice(tiny_car):
    problem = CarHorizon(tiny_car)
    rng = np.random.default_rng(0)
    x0 = CarModel(tiny_car).sample_initial(8, rng)
    v = problem.sample_disturbances(8, rng)
    u = np.zeros((problem.horizon, 1))
    pool = PoolEvaluator(problem, 2, capacity=8)
    try:
        names = [shm.name.lstrip("/") for shm in pool._shm.values()]
        assert names and not any((Path("/dev/shm") / n).exists() for n in names)
        for proc in pool._procs:
            os.kill(proc.pid, signal.SIGINT)
        out = np.empty(8)
        pool.evaluate(x0, v, u, out)
        assert all(proc.is_alive() for proc in pool._procs)
        np.testing.assert_array_equal(out, log_reward(problem, x0, v, u))
    finally:
        pool.close()
    pool.close()
    assert not any(proc.is_alive() for proc in pool._procs)


@pytest.mark.parametrize("workers", [0, 65, 2.0])
def test_pool_size_is_bounded_with_a_named_message(tiny_car, workers):
    with pytest.raises(ConfigError, match=rf"workers = {workers!r} is out of range: allowed \[1, 64\]"):
        PoolEvaluator(CarHorizon(tiny_car), workers, capacity=8)
