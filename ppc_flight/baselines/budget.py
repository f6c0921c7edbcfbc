"""Fitting a controller to a compute budget per control step by a short measured calibration.

Compute per (later) control step is close to affine in a controller's knob ``n`` (SAME iterations,
MPPI samples, CEM population, IPOPT iterations): ``t(n) = a + b n``.  :func:`calibrate` measures
``t`` at two sizes with ``measure(n)`` (the median wall time of real control steps, e.g. a
closed loop on a calibration seed that no experiment uses), fits ``a`` and ``b``, takes
``n = (budget - a) / b`` and measures once more; while that step is off the budget by more
than ``tolerance`` (10 %) either way, the next ``n`` is interpolated between the two
measurements that bracket the budget most tightly (scaled by the ratio while none lies on one
side), and measured again (at most ``max_checks`` times).  The knob chosen is the measured one
whose time is closest to the budget (by ratio): measured times are noisy and not exactly affine,
and the last measurement need not be the best.  Every measurement is kept in the
:class:`Calibration`: the budget is what was measured, not what was assumed.  A budget below
the controller's fixed cost ``a`` gives the smallest knob (``below_floor``).

>>> cal = calibrate(lambda n: 1e-3 + 1e-5 * n, budget_s=2e-3, min_units=1, max_units=10**6)
>>> cal.units, round(cal.measured_s * 1e3, 6)
(100, 2.0)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Callable


@dataclass(frozen=True)
class Calibration:
    """The knob ``units`` chosen for ``budget_s``, the step time ``measured_s`` at it, whether the
    budget lies below the smallest knob's time (``below_floor``), and every ``(units, seconds)``
    measured (``points``)."""

    budget_s: float
    units: int
    measured_s: float
    below_floor: bool
    points: tuple[tuple[int, float], ...]

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, d: dict) -> "Calibration":
        return cls(float(d["budget_s"]), int(d["units"]), float(d["measured_s"]),
                   bool(d["below_floor"]), tuple((int(n), float(t)) for n, t in d["points"]))


def calibrate(measure: Callable[[int], float], budget_s: float, *, min_units: int,
              max_units: int, probe_units: int | None = None, tolerance: float = 0.10,
              max_checks: int = 3) -> Calibration:
    """The knob whose measured step time is within ``tolerance`` of ``budget_s`` either way
    (module docstring).  ``probe_units`` is the first size measured (default
    ``max(min_units, 16)``)."""
    n0 = max(min_units, probe_units or 16)
    n1 = min(max_units, 4 * n0)
    points = [(n0, measure(n0)), (n1, measure(n1))]
    (a_n, a_t), (b_n, b_t) = points
    slope = max((b_t - a_t) / (b_n - a_n), 1e-12) if b_n > a_n else max(a_t / a_n, 1e-12)
    fixed = max(a_t - slope * a_n, 0.0)
    units = int((budget_s - fixed) / slope)
    below = units < min_units
    units = max(min_units, min(max_units, units))
    points.append((units, measure(units)))
    for _ in range(max_checks):
        units, t = _closest(points, budget_s)
        if (abs(t / budget_s - 1) <= tolerance or (units == min_units and t > budget_s)
                or (units == max_units and t < budget_s)):
            break
        guess = max(min_units, min(max_units, _next_units(points, budget_s)))
        if any(n == guess for n, _ in points):
            break
        points.append((guess, measure(guess)))
    units, t = _closest(points, budget_s)
    return Calibration(float(budget_s), int(units), float(t), bool(below or t > budget_s *
                                                                   (1 + tolerance)),
                       tuple(points))


def _closest(points: list[tuple[int, float]], budget_s: float) -> tuple[int, float]:
    """The measurement whose time is closest to the budget by ratio."""
    return min(points, key=lambda p: abs(math.log(max(p[1], 1e-15) / budget_s)))


def _next_units(points: list[tuple[int, float]], budget_s: float) -> int:
    """The knob to measure next: linear between the fastest measurement above the budget and the
    slowest below it, or the closest one scaled by the ratio while one side has none."""
    below = [p for p in points if p[1] < budget_s]
    above = [p for p in points if p[1] >= budget_s]
    if below and above:
        (n_lo, t_lo), (n_hi, t_hi) = max(below, key=lambda p: p[1]), min(above, key=lambda p: p[1])
        if t_hi > t_lo:
            return int(round(n_lo + (n_hi - n_lo) * (budget_s - t_lo) / (t_hi - t_lo)))
    n, t = _closest(points, budget_s)
    return int(n * budget_s / t)
