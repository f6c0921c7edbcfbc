"""Confidence intervals of what an experiment reports over seeds: rates, means and comparisons.

* :func:`wilson_interval` -- the 95 % Wilson score interval of a success rate ``s / n`` (it stays
  inside [0, 1] and is not degenerate at 0 or n successes, unlike the normal approximation);
* :func:`t_interval` -- the mean of a sample with the 95 % Student-t interval of the mean;
* :func:`probability_of_improvement` -- the probability that an episode of one controller is
  better than an episode of another, averaged over tasks (budgets), with its 95 % stratified
  bootstrap interval (Agarwal et al., "Deep reinforcement learning at the edge of the statistical
  precipice", NeurIPS 2021, the ``rliable`` library's definition).

>>> [round(v, 3) for v in wilson_interval(19, 20)]
[0.764, 0.991]
>>> wilson_interval(0, 20)[0], wilson_interval(6, 6)[1]
(0.0, 1.0)
>>> [round(v, 3) for v in t_interval([1.0, 2.0, 3.0])]
[2.0, -0.484, 4.484]
>>> probability_of_improvement([[1.0, 2.0]], [[3.0, 4.0]], lower_is_better=True)
(1.0, 1.0, 1.0)
"""

from __future__ import annotations

import math

import numpy as np


def wilson_interval(successes: int, n: int, z: float = 1.96) -> list[float] | None:
    """``[lower, upper]`` of the Wilson score interval of the rate ``successes / n`` at the normal
    quantile ``z`` (1.96: 95 %); None for ``n = 0``."""
    if n == 0:
        return None
    p, z2 = successes / n, z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * np.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    # at 0 and n successes the bound is exactly 0 and 1; computed, it may round to either side
    lower = 0.0 if successes == 0 else max(0.0, float(centre - half))
    upper = 1.0 if successes == n else min(1.0, float(centre + half))
    return [min(lower, p), max(upper, p)]


def t_interval(values: list[float]) -> tuple[float | None, float | None, float | None]:
    """``(mean, lower, upper)``: the sample mean and the 95 % Student-t interval of the mean;
    ``(None, None, None)`` for no values, the bounds None for one."""
    from scipy import stats

    if not values:
        return None, None, None
    mean = float(np.mean(values))
    if len(values) < 2:
        return mean, None, None
    half = stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / math.sqrt(len(values))
    return mean, mean - float(half), mean + float(half)


def _improvement(x: np.ndarray, y: np.ndarray, sign: float) -> np.ndarray:
    """``P(X better than Y)`` of one task, ties counted one half: the Mann-Whitney statistic
    ``U / (n m)`` of ``x`` ``(..., n)`` against ``y`` ``(..., m)`` over their last axis (leading
    axes: bootstrap draws); ``sign`` -1 where lower is better."""
    d = sign * (x[..., :, None] - y[..., None, :])
    return np.mean((d > 0) + 0.5 * (d == 0), axis=(-2, -1))


def probability_of_improvement(x_by_task, y_by_task, *, lower_is_better: bool,
                               resamples: int = 2000, seed: int = 0
                               ) -> tuple[float, float, float] | None:
    """``(P, lower, upper)``: the probability that a run of X beats a run of Y, the mean over tasks
    of each task's ``P(X_m > Y_m)`` (Mann-Whitney, ties one half), and its 95 % percentile
    interval from ``resamples`` stratified bootstrap draws (the runs of each controller resampled
    with replacement within each task, as ``rliable`` does; ``seed`` makes it reproducible).
    ``x_by_task`` and ``y_by_task`` hold one sequence of per-episode values per task (numbers, or
    booleans for a rate: True is better); a task where either has no value is left out, and
    None is returned when none is left.  Values are compared as ``1.0 * value``, better meaning
    lower where ``lower_is_better``."""
    sign = -1.0 if lower_is_better else 1.0
    tasks = [(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
             for x, y in zip(x_by_task, y_by_task) if len(x) and len(y)]
    if not tasks:
        return None
    point = float(np.mean([_improvement(x, y, sign) for x, y in tasks]))
    rng = np.random.default_rng(seed)
    draws = np.zeros(resamples)
    for x, y in tasks:
        xi = rng.integers(0, len(x), (resamples, len(x)))
        yi = rng.integers(0, len(y), (resamples, len(y)))
        draws += _improvement(x[xi], y[yi], sign)
    draws /= len(tasks)
    lower, upper = np.percentile(draws, [2.5, 97.5])
    return point, float(min(lower, point)), float(max(upper, point))
