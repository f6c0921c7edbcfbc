"""The true car up the hill: the plant of the closed loop (paper Section 5.1).

Each control interval holds the thrust ``u`` for ``substeps`` Euler steps of (20) with one fresh
friction draw ``v ~ N(0.05, 0.02^2)`` (:func:`ppc_flight.carhill.dynamics.trajectory`, the state
box as ``model.plant_bounds`` says); the observation is ``y = x + w``,
``w ~ N(0, diag(0.01^2, 0.001^2))``.  Both draws come from the plant's own generator, in the order
observation, friction, observation, ..., so a seed gives the same disturbances to any controller.
"""

from __future__ import annotations

import numpy as np

from ppc_flight.carhill import dynamics
from ppc_flight.carhill.problem import CarModel
from ppc_flight.core.system import SimulatedPlant


class CarPlant(SimulatedPlant):
    """The :class:`~ppc_flight.core.loop.Plant` of car up the hill, started at ``model.start``
    (:class:`~ppc_flight.core.system.SimulatedPlant`).

    Records ``states`` (control instants, ``(K + 1, 2)``), ``fine_states`` (every Euler step) and
    ``controls`` (the applied thrusts, ``(K, 1)``) as it goes.
    """

    def __init__(self, model: CarModel, rng: np.random.Generator):
        super().__init__(model, rng)
        self.fine_states = [self.x.copy()]

    def interval(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """One control interval under thrust ``u`` ``(1,)`` with friction ``v`` ``(1,)``, every
        Euler step recorded."""
        seg = dynamics.trajectory(self.x, u, v, self.model.params)
        self.fine_states.extend(seg[1:].tolist())
        return seg[-1].copy()
