"""One closed-loop episode on a seed, with per-step random streams and an optional step log.

A seed's generators (:func:`episode_streams`): ``SeedSequence(seed)`` spawns the plant's generator
(its disturbances and observation noise: the same plant for every controller on the seed) and the
controller's per-step streams (:func:`~ppc_flight.core.loop.step_streams`: control instant k
draws from its own stream, whatever ran before).  With per-step streams an episode resumes
mid-way: :func:`run_episode` with a :class:`~ppc_flight.core.step_log.StepLog` writes every step
before its control is applied and replays what the log already holds, bit-identically, before it
plans on (:mod:`ppc_flight.core.loop`).

>>> plant_rng, streams = episode_streams(3)
>>> bool(episode_streams(3)[1](5).random() == streams(5).random())
True
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ppc_flight.core.controller import Controller
from ppc_flight.core.loop import RUNNING, ClosedLoop, Plant, run_closed_loop, step_streams
from ppc_flight.core.step_log import StepLog

#: the status of an episode that ran all its steps without a terminal plant status
OK = "ok"


def episode_streams(seed: int) -> tuple[np.random.Generator, Callable[[int], np.random.Generator]]:
    """``(plant generator, per-step controller streams)`` of ``seed`` (module docstring)."""
    plant_seed, controller_seed = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(plant_seed), step_streams(controller_seed)


def episode_status(loop: ClosedLoop) -> str:
    """``"ok"`` for an episode that ran all its steps, else the plant's terminal status."""
    return OK if loop.status == RUNNING else loop.status


def run_episode(controller: Controller, plant: Plant, n_steps: int,
                streams: np.random.Generator | Callable[[int], np.random.Generator], *,
                fingerprint: dict | None = None, log: StepLog | None = None,
                progress: bool = False, label: str = "episode") -> ClosedLoop:
    """``controller`` on ``plant`` for at most ``n_steps`` control steps, drawing from
    ``streams`` (per-step streams, or one generator for the episode).  With ``log`` (per-step
    streams only) the episode ``fingerprint`` (everything that determines it) is checked against
    the log's, the logged steps are replayed, and every new step is logged before its control is
    applied; the log's end record carries the final status (``"ok"`` or the plant's)."""
    taken = log.open(fingerprint or {}) if log is not None else []

    def write(decision, y, _plant) -> None:
        log.step(decision, y, np.empty(0))

    loop = run_closed_loop(controller, plant, n_steps, streams, taken=taken,
                           on_decision=write if log is not None else None, progress=progress,
                           label=label)
    if log is not None:
        log.finish(episode_status(loop), len(loop.decisions))
    return loop
