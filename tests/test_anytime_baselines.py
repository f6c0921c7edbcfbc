"""The baselines against a deadline: a plan ends at its deadline (within a batch or an iteration)
and does more with a later one; ``Budget(work=plan.work)`` redoes it bit for bit; the configured
work (``budget=None``) plans as before budgets existed and is what a replay of its work plans; and
a clock past the deadline leaves the least work, still a plan.  A clock that ticks once per reading fixes the work exactly: where the clock is read."""

from __future__ import annotations

import time

import numpy as np
import pytest
from linear_problem import LinearHorizon

from ppc_flight.baselines import cem, mppi
from ppc_flight.baselines import planner as sampling
from ppc_flight.baselines.cem import CEMConfig, CEMPlanner
from ppc_flight.baselines.mppi import MPPIConfig, MPPIPlanner
from ppc_flight.core.filter import FilterState
from ppc_flight.core.planner import DEADLINE_HEADROOM, Budget, Replicates

RNG_SEED = 11


class Ticks:
    """A stand-in for the ``time`` module whose ``perf_counter`` reads 0, 1, 2, ... (s)."""

    def __init__(self):
        self.now = -1.0

    def perf_counter(self) -> float:
        self.now += 1.0
        return self.now


class Stopped:
    """A stand-in for the ``time`` module whose clock is past every deadline."""

    @staticmethod
    def perf_counter() -> float:
        return 1e12


def linear_case():
    """The linear-Gaussian horizon, a posterior of 40 weighted particles, a zero warm start."""
    rng = np.random.default_rng(3)
    posterior = FilterState(rng.normal(1.0, 0.5, (40, 1)), np.full(40, 1 / 40), 0.0, 1.0)
    problem = LinearHorizon()
    return problem, np.zeros((problem.horizon, 1)), Replicates(posterior, None), np.array([1.0])


SAMPLING = {"mppi": lambda units: MPPIPlanner(LinearHorizon(), MPPIConfig(
                samples=units, iterations=2, sigma=(0.5,), control_cost=0.5, smoothing=2)),
            "cem": lambda units: CEMPlanner(LinearHorizon(), CEMConfig(
                population=units, iterations=2, momentum=0.2))}


def use_clock(monkeypatch, clock, *modules):
    """``clock`` as the ``time`` module of ``modules`` (the plan's and the batches')."""
    for module in modules:
        monkeypatch.setattr(module, "time", clock)


def plan(planner, budget=None, case=linear_case):
    _, u_init, replicates, y = case()
    return planner.plan(u_init, replicates, y, np.random.default_rng(RNG_SEED), budget)


def timed(planner, span_s: float, case=linear_case):
    """A plan against a deadline ``span_s`` ahead and how late it ended (s)."""
    deadline = time.perf_counter() + span_s
    p = plan(planner, Budget(deadline=deadline), case)
    return p, time.perf_counter() - deadline


@pytest.mark.parametrize("name", list(SAMPLING))
def test_sampling_plan_ends_at_its_deadline_and_does_more_with_a_later_one(name):
    planner = SAMPLING[name](4000)
    plan(planner)                                        # compiles the kernel
    early, late_by = timed(planner, 0.002)
    assert late_by < 0.5 * 0.002 + 0.003
    later, late_by = timed(planner, 0.012)
    assert late_by < 0.5 * 0.012 + 0.003
    assert sum(later.work) > sum(early.work)
    assert all(w <= DEADLINE_HEADROOM * 4000 for w in later.work)
    assert later.evaluations == 8 * sum(later.work)     # 8 replicates per candidate


@pytest.mark.parametrize("name", list(SAMPLING))
def test_sampling_replay_of_the_work_is_bit_identical(name):
    planner = SAMPLING[name](2000)
    plan(planner)
    original, _ = timed(planner, 0.004)
    again = plan(planner, Budget(work=original.work))
    assert np.array_equal(again.u, original.u)
    assert again.work == original.work
    assert again.evaluations == original.evaluations and again.info == original.info


#: the configured plans of 100 candidates, as the planners made them before they had budgets
CONFIGURED = {"mppi": [-0.523239412425473, -0.2984711698896713, -0.1321494723698285],
              "cem": [-0.7907858537120277, -0.14430906885825032, -0.13304912416401748]}


@pytest.mark.parametrize("name", list(SAMPLING))
def test_sampling_configured_work_is_unchanged_and_is_its_replay(name):
    planner = SAMPLING[name](100)
    configured = plan(planner)
    assert configured.u.ravel() == pytest.approx(CONFIGURED[name], rel=1e-12, abs=1e-15)
    assert configured.work == (100, 100) and configured.evaluations == 1600
    replayed = plan(planner, Budget(work=configured.work))     # batches of 7 and a last of 2
    assert np.array_equal(replayed.u, configured.u) and replayed.info == configured.info


@pytest.mark.parametrize("name, least", [("mppi", 1), ("cem", 2)])
def test_sampling_past_deadline_does_one_batch_per_iteration(name, least, monkeypatch):
    use_clock(monkeypatch, Stopped, sampling, mppi, cem)
    for units, batch in ((100, 7), (16, 1), (4, 1)):
        p = plan(SAMPLING[name](units), Budget(deadline=0.0))
        assert p.work == (max(batch, least),) * 2
        assert p.u.shape == (3, 1) and np.isfinite(p.u).all()


@pytest.mark.parametrize("name", list(SAMPLING))
def test_sampling_iterations_share_the_deadline(name, monkeypatch):
    """t0 = 0 and the deadline at 10: iteration 0 runs until its share 5 (reads 1-4 let a batch
    through, 5 stops it), iteration 1 until 10 (reads 6-9, 10 stops it); so 5 batches each."""
    use_clock(monkeypatch, Ticks(), sampling, mppi, cem)
    assert plan(SAMPLING[name](100), Budget(deadline=10.0)).work == (35, 35)
    use_clock(monkeypatch, Ticks(), sampling, mppi, cem)  # headroom: 4 x 100 in batches of 7
    assert plan(SAMPLING[name](100), Budget(deadline=1e3)).work == (400, 400)
