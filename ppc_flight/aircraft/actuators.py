"""F-16 control-surface actuators: first-order lag with rate and position limits.

With JSBSim's flight control system switched off the plant writes surface positions
directly, so the actuator dynamics live here, and the planner uses the very same model.  Each of the
surface channels j (elevator, aileron, rudder; degrees) is the first-order servo commonly used with
the Stevens & Lewis F-16 (servo data of NASA TP-1538, Nguyen et al. 1979)::

    d(delta_j)/dt = sat_{+-rate_j}( (cmd_j - delta_j) / tau_j ),   delta_j in [lo_j, hi_j]

with tau = 1/20.2 s for all three and rate limits 60 / 80 / 120 deg/s.  The throttle channel has no
actuator (tau = 0: the engine's own power lag is in the engine model) and passes through.

Discretisation over a step ``dt`` with the command held (sample-and-hold)::

    lag   = cmd + (delta - cmd) * exp(-dt / tau)          # exact solution of the unsaturated lag
    delta = clip(delta + clip(lag - delta, -rate*dt, rate*dt), lo, hi)

The unsaturated response is exact for any ``dt`` (plant 1/120 s and planner 0.02 s agree); while the
rate limit binds the surface moves at exactly ``rate``.  Arrays are ``(B, 4)`` over the controls
``[throttle 0-1, elevator deg, aileron deg, rudder deg]`` (the Stevens-Lewis input order).

Example
-------
>>> import numpy as np
>>> act = ActuatorConfig()
>>> pos = np.zeros((1, 4)); cmd = np.array([[0.5, 10.0, 0.0, 0.0]])
>>> out = actuator_step(pos, cmd, 0.02, act.tau_s_array(), act.rate_array(), act.lo_array(),
...                     act.hi_array())
>>> float(out[0, 0]), round(float(out[0, 1]), 4)   # throttle passes, elevator rate-limited
(0.5, 1.2)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppc_flight.util.validation import param, validate
from ppc_flight.util.jit import kernel

CONTROL_NAMES = ("throttle", "elevator_deg", "aileron_deg", "rudder_deg")


@dataclass(frozen=True)
class ActuatorConfig:
    """Actuator time constants, rate limits and position limits (Stevens & Lewis F-16 servos)."""

    tau_s: float = param(1.0 / 20.2, lo=0.0, hi=1.0,
                         doc="surface servo time constant, s (0 = no lag)")
    elevator_rate_dps: float = param(60.0, lo=0.0, lo_open=True, doc="elevator rate limit, deg/s")
    aileron_rate_dps: float = param(80.0, lo=0.0, lo_open=True, doc="aileron rate limit, deg/s")
    rudder_rate_dps: float = param(120.0, lo=0.0, lo_open=True, doc="rudder rate limit, deg/s")
    elevator_max_deg: float = param(25.0, lo=0.0, hi=45.0, lo_open=True,
                                    doc="elevator position limit +-, deg")
    aileron_max_deg: float = param(21.5, lo=0.0, hi=45.0, lo_open=True,
                                   doc="aileron position limit +-, deg")
    rudder_max_deg: float = param(30.0, lo=0.0, hi=45.0, lo_open=True,
                                  doc="rudder position limit +-, deg")

    def __post_init__(self):
        validate(self)

    def tau_s_array(self) -> np.ndarray:
        """(4,) time constants, s; throttle 0 (pass-through)."""
        return np.array([0.0, self.tau_s, self.tau_s, self.tau_s])

    def rate_array(self) -> np.ndarray:
        """(4,) rate limits per second; throttle unlimited."""
        return np.array([np.inf, self.elevator_rate_dps, self.aileron_rate_dps,
                         self.rudder_rate_dps])

    def lo_array(self) -> np.ndarray:
        """(4,) lower position limits: throttle 0, surfaces -max."""
        return np.array([0.0, -self.elevator_max_deg, -self.aileron_max_deg, -self.rudder_max_deg])

    def hi_array(self) -> np.ndarray:
        """(4,) upper position limits: throttle 1, surfaces +max."""
        return np.array([1.0, self.elevator_max_deg, self.aileron_max_deg, self.rudder_max_deg])


@kernel
def step_constants(dt, tau_s, rate, decay, step_max):
    """The per-step constants of :func:`actuator_row_step` for a step of ``dt`` s: ``decay``
    ``exp(-dt / tau)`` (0 where tau = 0) and ``step_max`` ``rate * dt``, each (4,), written."""
    for j in range(tau_s.shape[0]):
        decay[j] = np.exp(-dt / tau_s[j]) if tau_s[j] > 0.0 else 0.0
        step_max[j] = rate[j] * dt


@kernel(inline="always")
def actuator_row_step(pos, cmd, decay, step_max, lo, hi):
    """Advance one row of actuator positions ``pos`` (4,) in place under held commands ``cmd``
    (4,) by one step with the constants of :func:`step_constants`; no allocation (the planner's
    rollouts call it 16 times per control interval)."""
    for j in range(pos.shape[0]):
        lag = cmd[j] + (pos[j] - cmd[j]) * decay[j]
        move = min(max(lag - pos[j], -step_max[j]), step_max[j])
        pos[j] = min(max(pos[j] + move, lo[j]), hi[j])


@kernel
def actuator_step(pos, cmd, dt, tau_s, rate, lo, hi):
    """Advance the actuator positions ``pos`` (B, 4) by ``dt`` s under held commands ``cmd`` (B, 4).

    ``tau_s``, ``rate``, ``lo``, ``hi`` are (4,) (see :class:`ActuatorConfig`); returns a new (B, 4)
    array.  Commands outside ``[lo, hi]`` are followed up to the limit.
    """
    decay = np.empty(tau_s.shape[0])
    step_max = np.empty(tau_s.shape[0])
    step_constants(dt, tau_s, rate, decay, step_max)
    out = pos.copy()
    for b in range(pos.shape[0]):
        actuator_row_step(out[b], cmd[b], decay, step_max, lo, hi)
    return out
