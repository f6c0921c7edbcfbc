"""The closed loop (ppc_flight.core.loop): order of events, early stop, compile time kept apart."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from ppc_flight.core import (Controller, Plant, ReplayMismatch, TakenStep, run_closed_loop,
                             step_streams)


@dataclass(frozen=True)
class _Decision:
    k: int
    u: np.ndarray
    wall_s: float
    diagnostics: object = None


class _ScriptedController:
    """Applies u_k = k + the last observation; logs every call."""

    def __init__(self, events):
        self.events = events

    def warm_up(self, y0):
        self.events.append(("warm_up", float(y0[0])))

    def start(self, y0, rng):
        self.events.append(("start", float(y0[0])))
        return _Decision(0, np.array([y0[0]]), 0.5)

    def step(self, previous, y, rng):
        self.events.append(("step", previous.k + 1, float(y[0])))
        return _Decision(previous.k + 1, np.array([previous.k + 1 + y[0]]), 0.25)


class _CountingPlant:
    """x_{k+1} = x_k + u_k, observed exactly; terminal once x exceeds ``limit``."""

    def __init__(self, events, limit=np.inf):
        self.events, self.limit, self.x, self.status = events, limit, 0.0, "running"

    def observe(self):
        self.events.append(("observe", self.x))
        return np.array([self.x])

    def apply(self, u):
        self.events.append(("apply", float(u[0])))
        self.x += float(u[0])
        if self.x > self.limit:
            self.status = "too_far"
        return self.status


def test_events_in_order_and_compute_summed():
    events = []
    ctrl, plant = _ScriptedController(events), _CountingPlant(events)
    assert isinstance(ctrl, Controller) and isinstance(plant, Plant)
    seen = []
    loop = run_closed_loop(ctrl, plant, 3, np.random.default_rng(0),
                           on_decision=lambda d, y, p: seen.append((d.k, float(y[0]), p.x)))
    assert events == [("observe", 0.0), ("warm_up", 0.0), ("start", 0.0), ("apply", 0.0),
                      ("observe", 0.0), ("step", 1, 0.0), ("apply", 1.0),
                      ("observe", 1.0), ("step", 2, 1.0), ("apply", 3.0)]
    assert seen == [(0, 0.0, 0.0), (1, 0.0, 0.0), (2, 1.0, 1.0)]   # before each apply
    assert [d.k for d in loop.decisions] == [0, 1, 2] and loop.status == "running"
    assert loop.compute_s == pytest.approx(0.5 + 2 * 0.25) and loop.first_s == 0.5
    assert loop.compile_s >= 0.0


def test_stops_at_a_terminal_status():
    events = []
    loop = run_closed_loop(_ScriptedController(events), _CountingPlant(events, limit=2.0), 10,
                           np.random.default_rng(0))
    assert loop.status == "too_far" and len(loop.decisions) == 3      # x: 0 -> 0 -> 1 -> 4
    assert events[-1] == ("apply", 3.0) and events.count(("observe", 4.0)) == 0


def test_a_given_first_observation_is_not_taken_again():
    events = []
    plant = _CountingPlant(events)
    run_closed_loop(_ScriptedController(events), plant, 2, np.random.default_rng(0),
                    y0=np.array([7.0]))
    assert events[:3] == [("warm_up", 7.0), ("start", 7.0), ("apply", 7.0)]
    assert events.count(("observe", 0.0)) == 0 and ("observe", 7.0) in events


class _FilteringController(_ScriptedController):
    """A resumable controller whose "filter" state is a running sum of draws from each step's
    stream, and whose control depends on that state and on a second (planning) draw."""

    def start(self, y0, rng):
        state = rng.random()                              # the filter's draw comes first
        return _Decision(0, np.array([y0[0] + state + rng.random()]), 0.5, (state, "plan0"))

    def step(self, previous, y, rng):
        state = previous.diagnostics[0] + rng.random()
        return _Decision(previous.k + 1, np.array([y[0] + state + rng.random()]), 0.25,
                         (state, f"plan{previous.k + 1}"))

    def replay(self, previous, y, taken, rng):
        state = rng.random() + (0.0 if previous is None else previous.diagnostics[0])
        return _Decision(0 if previous is None else previous.k + 1, taken.u, taken.wall_s,
                         (state, taken.plan))


def _noisy_run(n_steps, taken=(), seed=5):
    events = []
    plant = _CountingPlant(events)
    ctrl = _FilteringController(events)
    loop = run_closed_loop(ctrl, plant, n_steps, step_streams(np.random.SeedSequence(seed)),
                           taken=taken)
    return loop, events


def test_replaying_taken_steps_with_per_step_streams_resumes_exactly():
    whole, events = _noisy_run(6)
    observed = [np.array([x]) for name, x in events if name == "observe"]
    for cut in range(0, 6):
        taken = [TakenStep(observed[k], d.u, d.diagnostics[1], d.wall_s)
                 for k, d in enumerate(whole.decisions[:cut])]
        resumed, _ = _noisy_run(6, taken)
        assert [d.u.tobytes() for d in resumed.decisions] == \
            [d.u.tobytes() for d in whole.decisions], cut
        assert resumed.compute_s == whole.compute_s
    # a taken observation that the plant does not reproduce is a one-line error naming the step
    taken[3] = TakenStep(observed[3] + 1e-12, whole.decisions[3].u, "plan3", 0.25)
    with pytest.raises(ReplayMismatch, match="observation at step 3 differs"):
        _noisy_run(6, taken)


def test_replay_needs_per_step_streams_and_a_resumable_controller():
    taken = [TakenStep(np.array([0.0]), np.array([0.0]), None, 0.0)]
    with pytest.raises(ValueError, match="per-step streams"):
        run_closed_loop(_FilteringController([]), _CountingPlant([]), 2, np.random.default_rng(0),
                        taken=taken)
    with pytest.raises(TypeError, match="cannot replay"):
        run_closed_loop(_ScriptedController([]), _CountingPlant([]), 2,
                        step_streams(np.random.SeedSequence(0)), taken=taken)


def test_per_step_streams_differ_from_step_to_step_and_repeat_for_the_same_step():
    """Control instant k draws from its own stream: different numbers at every step (the step
    index is part of the spawn key), the same numbers for the same step however often it runs."""
    streams = step_streams(np.random.SeedSequence(11))
    first = [streams(k).random(4) for k in range(32)]
    assert len({row.tobytes() for row in first}) == 32
    np.testing.assert_array_equal(streams(5).random(4), first[5])
    other = step_streams(np.random.SeedSequence(12))
    assert not np.array_equal(other(5).random(4), first[5])
