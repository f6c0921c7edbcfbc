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
from ppc_flight.core.loop import RUNNING


class CarPlant:
    """The :class:`~ppc_flight.core.loop.Plant` of car up the hill, started at ``model.start``.

    Records ``states`` (control instants, ``(K + 1, 2)``), ``fine_states`` (every Euler step) and
    ``controls`` (the applied thrusts) as it goes.
    """

    def __init__(self, model: CarModel, rng: np.random.Generator):
        self.model = model
        self.rng = rng
        x = np.asarray(model.config.model.start, dtype=float)
        self.x = x.copy()
        self.states, self.fine_states, self.controls = [x.copy()], [x.copy()], []
        self.status = RUNNING
        self._params = model.params

    def observe(self) -> np.ndarray:
        """``y = x + w`` of the present state, ``(2,)``."""
        return self.model.observe(self.x, self.rng)

    def apply(self, u: np.ndarray) -> str:
        """One control interval under thrust ``u`` ``(1,)``; ``"non_finite"`` if the state diverges."""
        self.controls.append(float(u[0]))
        seg = dynamics.trajectory(self.x, u.astype(float), self.model.sample_friction(1, self.rng),
                                  self._params)
        self.x = seg[-1].copy()
        self.states.append(self.x.copy())
        self.fine_states.extend(seg[1:].tolist())
        if not np.all(np.isfinite(self.x)):
            self.status = "non_finite"
        return self.status
