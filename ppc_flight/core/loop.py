"""The closed loop: a controller flying a plant, one control interval at a time (paper Section 1).

    y_0 = plant.observe();  d_0 = controller.start(y_0)
    for k = 0, 1, ...:  [k >= 1: y_k = plant.observe();  d_k = controller.step(d_{k-1}, y_k)]
                        plant.apply(d_k.u)          # one control interval; stop at a terminal status

A :class:`Plant` is the "real" system: the true car, the JSBSim F-16.  Its randomness (process
noise, observation noise) is its own, drawn from a generator it was given, so that every controller
run on the same seed meets the same disturbances.  The :class:`~ppc_flight.core.controller.Controller`
draws from the ``rng`` passed to :func:`run_closed_loop`: either one generator for the whole loop,
or **per-step streams** ``rng(k)``, e.g. :func:`step_streams`, which give control instant k its own
generator ``default_rng(SeedSequence(entropy, spawn_key=spawn_key + (k,)))``.

**Resuming.**  Per-step streams make a loop resumable: ``taken`` lists the steps an earlier run
already took (:class:`TakenStep`: y_k, u_k and the plan u*_k, read back from its log).  The loop
replays them in the original order -- ``plant.observe()`` (checked bit for bit against the logged
y_k: :class:`ReplayMismatch` otherwise), the controller's :meth:`ResumableController.replay`, which
brings its own state forward (the particle filter) drawing the same first numbers from stream k as
the original step did, and ``plant.apply(u_k)`` -- then plans on from step ``len(taken)`` exactly as
the uninterrupted run would have (the plant, deterministic given its seeded generator, has consumed
it identically).  ``on_decision`` is not called for replayed steps (their records were logged).

>>> streams = step_streams(np.random.SeedSequence(7))
>>> bool(streams(3).random() == streams(3).random())        # step 3's stream, whatever ran before
True

Compilation is kept out of the timings: the controller's :meth:`warm_up` runs first (announced on
stderr when ``progress`` is on), its time is reported as ``compile_s``, and the progress bar and its
ETA start after it.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Callable, Protocol, Sequence, runtime_checkable

import numpy as np

from ppc_flight.core.controller import Controller, Decision, ResumableController, TakenStep
from ppc_flight.errors import PPCInputError
from ppc_flight.util.progress import Progress

RUNNING = "running"


@runtime_checkable
class Plant(Protocol):
    """The controlled system.  ``status`` is ``"running"`` until the plant reaches a terminal state
    (any other string says which: e.g. ``"ground_contact"``, ``"non_finite"``)."""

    status: str

    def observe(self) -> np.ndarray:
        """The observation ``y_k`` of the present state (noise drawn from the plant's generator)."""

    def apply(self, u: np.ndarray) -> str:
        """Hold the control ``u`` ``(nu,)`` for one control interval; returns :attr:`status`."""


@dataclass(frozen=True)
class ClosedLoop:
    """A finished closed loop: the controller's ``decisions`` (one per applied control, k = 0..K-1),
    the plant's final ``status``, the controller's compute time ``compute_s`` (all decisions),
    ``first_s`` (the first decision) and ``compile_s`` (the warm-up before the loop)."""

    decisions: list
    status: str
    compute_s: float
    first_s: float
    compile_s: float


class ReplayMismatch(PPCInputError):
    """A replayed observation differs from the logged one: the log belongs to another plant,
    another seed or other software."""


def step_streams(seed: np.random.SeedSequence) -> Callable[[int], np.random.Generator]:
    """Per-step random streams: ``rng(k)`` is control instant k's own generator, the same however
    many steps ran before it in this process.  ``seed`` must be dedicated to the controller (its
    ``spawn`` children would coincide with the step streams)."""
    def stream(k: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(
            seed.entropy, spawn_key=tuple(seed.spawn_key) + (k,), pool_size=seed.pool_size))
    return stream


def _check_replayed(k: int, y: np.ndarray, logged: np.ndarray) -> None:
    """Bit-for-bit equality of the replayed observation ``y`` and the logged one."""
    y, logged = np.asarray(y, dtype=np.float64), np.asarray(logged, dtype=np.float64)
    if y.shape == logged.shape and y.tobytes() == logged.tobytes():
        return
    if y.shape != logged.shape:
        detail = f"shape {y.shape} vs {logged.shape} logged"
    else:
        i = int(np.flatnonzero(y.view(np.int64) != logged.view(np.int64))[0])
        detail = f"y[{i}] = {y[i]!r} vs {logged[i]!r} logged"
    raise ReplayMismatch(f"resume: the replayed observation at step {k} differs from the logged "
                         f"one ({detail}): the log was written by another plant, seed or software")


def run_closed_loop(controller: Controller, plant: Plant, n_steps: int,
                    rng: np.random.Generator | Callable[[int], np.random.Generator],
                    *, y0: np.ndarray | None = None, taken: Sequence[TakenStep] = (),
                    on_decision: Callable[[Decision, np.ndarray, Plant], str | None] | None = None,
                    progress: bool = False, label: str = "closed loop") -> ClosedLoop:
    """Run ``controller`` on ``plant`` for at most ``n_steps`` control intervals (fewer if the plant
    reaches a terminal status).  ``rng`` is one generator for the whole loop or per-step streams
    ``rng(k)`` (:func:`step_streams`); ``taken`` (per-step streams and a
    :class:`ResumableController` only) are steps already taken, replayed first (module
    docstring).  ``y0`` is the first observation if the caller has already taken it (e.g. to
    build its model around it), else the loop takes it.  ``on_decision(decision, y, plant)`` is
    called before each planned control is applied (e.g. to record the plant's true state or log
    the step); the text it returns is shown on the progress line."""
    if isinstance(rng, np.random.Generator):
        if taken:
            raise ValueError("replaying taken steps needs per-step streams, not one generator")
        one = rng
        rng = lambda k: one  # noqa: E731 - the whole loop draws from one generator
    if taken and not isinstance(controller, ResumableController):
        raise TypeError(f"{type(controller).__name__} cannot replay taken steps (no replay method)")
    y = plant.observe() if y0 is None else y0
    t0 = time.perf_counter()
    if len(taken) < n_steps:          # a loop that only replays plans nothing: nothing to compile
        if progress:
            print(f"{label}: loading the kernels (compiled on a first run) ...",
                  file=sys.stderr, flush=True)
        controller.warm_up(y)
    compile_s = time.perf_counter() - t0
    decisions = []
    decision = None
    with Progress(n_steps, label, enabled=progress) as bar:
        for k in range(n_steps):
            if k > 0:
                y = plant.observe()
            info = None
            if k < len(taken):
                _check_replayed(k, y, taken[k].y)
                decision = controller.replay(decision, y, taken[k], rng(k))
            else:
                decision = (controller.start(y, rng(k)) if k == 0
                            else controller.step(decision, y, rng(k)))
                info = on_decision(decision, y, plant) if on_decision is not None else None
            decisions.append(decision)
            status = plant.apply(decision.u)
            bar.update(1, info or "")
            if status != RUNNING:
                break
    return ClosedLoop(decisions, plant.status, float(sum(d.wall_s for d in decisions)),
                      decisions[0].wall_s, compile_s)
