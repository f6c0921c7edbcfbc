"""The episode of a simulated problem: what the registry's ``episode`` contract asks
(:mod:`ppc_flight.harness.problem`) built from the problem's setting and its outcome.

A problem whose plant is its own model simulated (:class:`~ppc_flight.core.system.SimulatedPlant`,
or a plant made from the setting's model and the seed's generator) gives three things: its
``setting(config)``, the number of control ``steps(config)`` and the ``outcome(config, states,
controls)`` of an episode from the true states ``(K + 1, nx)`` at the control instants and the
applied controls ``(K, nu)`` (its success test and metrics, a JSON-ready dict).  The harness does
the rest, the same for every such problem: the seed's streams (:func:`~ppc_flight.core.episode.
episode_streams`), the plant, the controller that ``build(setting, stack)`` makes, its resources
closed at the end, the closed loop with the step log (``log``: resumable mid-way, bit-identical),
and the record (:func:`loop_record` and the states and controls).

The step log's fingerprint is ``{"problem": name, "config": to_dict(config), "seed", "steps"}``
with the name of the :class:`~ppc_flight.harness.problem.Problem` the episode is registered with
(the entry binds it: :meth:`SimulatedEpisode.named`).  Such a problem has no scenarios.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from ppc_flight.core.episode import episode_status, episode_streams, run_episode
from ppc_flight.core.loop import ClosedLoop, Plant
from ppc_flight.core.setting import Setting
from ppc_flight.core.system import SimulatedPlant
from ppc_flight.util.validation import to_dict


def loop_record(seed: int, loop: ClosedLoop) -> dict:
    """The keys every episode record holds, from its closed loop: ``seed``, ``status`` (``"ok"``
    or the plant's terminal status), ``step_ms`` (compute per control step, ms), ``rollouts``
    (the planner's evaluations per step) and ``compile_s``."""
    return {"seed": seed, "status": episode_status(loop),
            "step_ms": [d.wall_s * 1e3 for d in loop.decisions],
            "rollouts": [d.plan.evaluations for d in loop.decisions], "compile_s": loop.compile_s}


@dataclass(frozen=True)
class SimulatedEpisode:
    """``episode(config, build, seed, *, steps=None, scenario=None, log=None) -> dict`` of a
    simulated problem (module docstring): ``setting(config)`` its
    :class:`~ppc_flight.core.setting.Setting`; ``steps(config)`` the control steps of an episode
    (e.g. ``operator.attrgetter("episode.steps")``); ``outcome(config, states (K + 1, nx),
    controls (K, nu))`` its metrics; ``plant(model, rng)`` the true system (default
    :class:`~ppc_flight.core.system.SimulatedPlant` of the setting's model), which records
    ``states`` and ``controls``; ``name`` the problem's, set by its entry.  The record: the keys
    of :func:`loop_record`, ``states`` ``(K + 1, nx)`` and ``controls`` ``(K, nu)`` as lists, and
    the outcome's."""

    setting: Callable[[Any], Setting]
    steps: Callable[[Any], int]
    outcome: Callable[[Any, np.ndarray, np.ndarray], dict]
    plant: Callable[[Any, np.random.Generator], Plant] = SimulatedPlant
    name: str = ""

    def named(self, name: str) -> SimulatedEpisode:
        """This episode of the problem ``name`` (its step logs' fingerprint)."""
        return self if name == self.name else replace(self, name=name)

    def __call__(self, cfg: Any, build, seed: int, *, steps: int | None = None, scenario=None,
                 log=None) -> dict:
        if scenario is not None:
            raise ValueError(f"problem {self.name}: a simulated problem has no scenarios")
        n = self.steps(cfg) if steps is None else steps
        plant_rng, streams = episode_streams(seed)
        setting = self.setting(cfg)
        plant = self.plant(setting.model, plant_rng)
        with contextlib.ExitStack() as stack:
            loop = run_episode(build(setting, stack), plant, n, streams, log=log, fingerprint={
                "problem": self.name, "config": to_dict(cfg), "seed": seed, "steps": n})
        states = np.array(plant.states)
        controls = np.array(plant.controls, dtype=np.float64).reshape(-1, setting.model.nu)
        return {**loop_record(seed, loop), "states": states.tolist(),
                "controls": controls.tolist(), **self.outcome(cfg, states, controls)}
