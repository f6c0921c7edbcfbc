"""The closed loop: a controller flying a plant, one control interval at a time (paper Section 1).

    y_0 = plant.observe();  d_0 = controller.start(y_0)
    for k = 0, 1, ...:  [k >= 1: y_k = plant.observe();  d_k = controller.step(d_{k-1}, y_k)]
                        plant.apply(d_k.u)          # one control interval; stop at a terminal status

A :class:`Plant` is the "real" system: the true car, the JSBSim F-16.  Its randomness (process
noise, observation noise) is its own, drawn from a generator it was given, so that every controller
run on the same seed meets the same disturbances.  The :class:`~ppc_flight.core.controller.Controller`
draws from the ``rng`` passed to :func:`run_closed_loop`.

Compilation is kept out of the timings: the controller's :meth:`warm_up` runs first (announced on
stderr when ``progress`` is on), its time is reported as ``compile_s``, and the progress bar and its
ETA start after it.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from ppc_flight.core.controller import Controller, Decision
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


def run_closed_loop(controller: Controller, plant: Plant, n_steps: int, rng: np.random.Generator,
                    *, y0: np.ndarray | None = None,
                    on_decision: Callable[[Decision, np.ndarray, Plant], str | None] | None = None,
                    progress: bool = False, label: str = "closed loop") -> ClosedLoop:
    """Run ``controller`` on ``plant`` for at most ``n_steps`` control intervals (fewer if the plant
    reaches a terminal status).  ``y0`` is the first observation if the caller has already taken
    it (e.g. to build its model around it), else the loop takes it.  ``on_decision(decision, y,
    plant)`` is called before each control is applied (e.g. to record the plant's true state); the
    text it returns is shown on the progress line."""
    y = plant.observe() if y0 is None else y0
    t0 = time.perf_counter()
    if progress:
        print(f"{label}: compiling kernels (first run only; cached afterwards) ...", file=sys.stderr,
              flush=True)
    controller.warm_up(y)
    compile_s = time.perf_counter() - t0
    decisions = []
    with Progress(n_steps, label, enabled=progress) as bar:
        decision = controller.start(y, rng)
        for k in range(n_steps):
            if k > 0:
                y = plant.observe()
                decision = controller.step(decision, y, rng)
            decisions.append(decision)
            info = on_decision(decision, y, plant) if on_decision is not None else None
            status = plant.apply(decision.u)
            bar.update(1, info or "")
            if status != RUNNING:
                break
    return ClosedLoop(decisions, plant.status, float(sum(d.wall_s for d in decisions)),
                      decisions[0].wall_s, compile_s)
