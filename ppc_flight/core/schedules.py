"""Annealing schedules rho(l) for the non-homogeneous SAME algorithm (paper Algorithm 1).

SAME samples ``p~^rho(u | h)`` (16); increasing ``rho(l)`` with the iteration ``l`` concentrates the
samples on the marginal MAP ``u*`` (14).  A schedule is an object with ``rho_sequence(L)`` giving the
integer ``rho(l)`` for ``l = 1..L`` as an ``(L,)`` array; it must be positive and non-decreasing.

>>> StepSchedule(hold=3, every=2).rho_sequence(8)
array([1, 1, 1, 2, 2, 3, 3, 4])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppc_flight.util.validation import param, validate
from ppc_flight.errors import ConfigError


@dataclass(frozen=True)
class StepSchedule:
    """The paper's schedule: ``rho = start`` for the first ``hold`` iterations, then ``+increment``
    every ``every`` iterations, capped at ``rho_max`` (0 = no cap).

    Car up the hill (Section 5.1.1): first horizon ``hold=10000, every=1000`` (rho reaches 41 after
    50000 iterations; the paper reports 40), later horizons ``hold=2000, every=500``.
    F-16 (Section 5.2.1, "rho was incremented every 1000 iterations", rho(1) = 1):
    ``hold=1000, every=1000`` / ``hold=500, every=500``.
    """

    hold: int = param(0, lo=0, doc="iterations at the starting rho")
    every: int = param(1000, lo=1, doc="iterations between increments after the hold")
    start: int = param(1, lo=1, doc="starting rho")
    increment: int = param(1, lo=0, doc="rho added at each step")
    rho_max: int = param(0, lo=0, doc="cap on rho (0 = none)")

    def __post_init__(self):
        validate(self)

    def rho_sequence(self, iterations: int) -> np.ndarray:
        l = np.arange(iterations)
        steps = np.where(l < self.hold, 0, (l - self.hold) // self.every + 1)
        rho = self.start + self.increment * steps
        if self.rho_max:
            rho = np.minimum(rho, self.rho_max)
        return rho.astype(np.int64)


@dataclass(frozen=True)
class ArraySchedule:
    """Any monotone schedule given explicitly; the last value is held beyond its end."""

    values: tuple[int, ...]

    def __post_init__(self):
        a = np.asarray(self.values)
        if a.ndim != 1 or a.size == 0 or np.any(a < 1) or np.any(np.diff(a) < 0):
            raise ConfigError(f"schedule values = {self.values!r} must be a non-empty, "
                              "non-decreasing sequence of integers >= 1")

    def rho_sequence(self, iterations: int) -> np.ndarray:
        a = np.asarray(self.values, dtype=np.int64)
        if iterations <= a.size:
            return a[:iterations].copy()
        return np.concatenate([a, np.full(iterations - a.size, a[-1], dtype=np.int64)])
