"""A problem's metrics over the episodes of one controller (and budget, grid point ...): the one
summary that ``ppc-flight run``, ``compare`` and ``sweep`` report.

For a rate metric ``m`` (:class:`~ppc_flight.harness.problem.Metric` of kind ``"rate"``):
``m_rate`` (the share of episodes where ``record[m]`` is true) and ``m_rate_lo``, ``m_rate_hi``
(the 95 % Wilson interval); for a mean metric: ``m_mean`` over the episodes where ``record[m]`` is
a finite number (None: it does not apply), and ``m_lo``, ``m_hi``, its 95 % interval
(:func:`~ppc_flight.core.stats.mean_interval`: Student-t for a metric of unbounded support, the
percentile bootstrap, inside the support, for a bounded one; None below two values).  Also
``episodes``, ``statuses`` (the distinct terminal statuses) and ``step_ms_mean`` / ``_lo`` /
``_hi``, the compute per control step (each episode's median over its later steps; non-negative,
:data:`STEP_MS_SUPPORT`).

>>> from ppc_flight.harness.problem import Metric
>>> records = [{"status": "ok", "step_ms": [9.0, 1.0, 3.0], "hit": h, "cost": c}
...            for h, c in ((True, 1.0), (False, 3.0))]
>>> s = summarise(records, (Metric("hit", "hit", "rate"), Metric("cost", "cost", "mean")))
>>> s["hit_rate"], s["cost_mean"], s["step_ms_mean"], s["episodes"]
(0.5, 2.0, 2.0, 2)
>>> round(s["cost_lo"], 2), s["step_ms_lo"], s["step_ms_hi"]   # cost: any sign; compute: >= 0
(-10.71, 2.0, 2.0)
"""

from __future__ import annotations

import numpy as np

from ppc_flight.core.stats import mean_interval, wilson_interval

#: the support of the compute per control step (ms)
STEP_MS_SUPPORT = (0.0, None)


def median_later_step_ms(record: dict) -> float | None:
    """The median compute of an episode's later control steps (ms; None with one step)."""
    later = record["step_ms"][1:]
    return float(np.median(later)) if later else None


def _finite(value) -> bool:
    return value is not None and bool(np.isfinite(value))


def summary_keys(metric) -> tuple[str, str, str]:
    """``(value, lower, upper)`` keys of ``metric`` in a summary (module docstring)."""
    if metric.kind == "rate":
        return f"{metric.key}_rate", f"{metric.key}_rate_lo", f"{metric.key}_rate_hi"
    return f"{metric.key}_mean", f"{metric.key}_lo", f"{metric.key}_hi"


def support(metric) -> tuple[float | None, float | None]:
    """Where ``metric``'s summary value and interval lie: [0, 1] for a rate, the declared support
    for a mean."""
    return (0.0, 1.0) if metric.kind == "rate" else metric.support


def error_bars(value, lower, upper, bounds: tuple[float | None, float | None]) -> np.ndarray:
    """Matplotlib's ``yerr`` ``(2, n)`` (distances below and above) of the points ``value`` with
    intervals ``[lower, upper]`` (None or NaN: no bar), the bars cut at ``bounds`` (a support), so
    that none is drawn outside it, even from a summary whose intervals leave it."""
    value, lower, upper = (np.array([np.nan if v is None else v for v in a], dtype=float)
                           for a in (value, lower, upper))
    for bound, cut in zip(bounds, (np.maximum, np.minimum)):     # NaN stays NaN: no bar
        if bound is not None:
            lower, upper = cut(lower, bound), cut(upper, bound)
    return np.nan_to_num(np.maximum([value - lower, upper - value], 0.0))


def summarise(records: list[dict], metrics) -> dict:
    """The summary of ``records`` (module docstring) for the problem's ``metrics``."""
    out: dict = {"episodes": len(records),
                 "statuses": sorted({str(r["status"]) for r in records})}
    for m in metrics:
        value, lo, hi = summary_keys(m)
        if m.kind == "rate":
            wins = sum(bool(m.value(r)) for r in records)
            ci = wilson_interval(wins, len(records)) or [None, None]
            out.update({value: wins / len(records) if records else None, lo: ci[0], hi: ci[1]})
        else:
            values = [m.value(r) for r in records]
            mean, low, high = mean_interval([v for v in values if _finite(v)], m.support)
            out.update({value: mean, lo: low, hi: high})
    steps = [s for s in (median_later_step_ms(r) for r in records) if s is not None]
    out["step_ms_mean"], out["step_ms_lo"], out["step_ms_hi"] = mean_interval(steps,
                                                                              STEP_MS_SUPPORT)
    return out
