"""Confidence intervals of what an experiment reports over seeds: rates, means and comparisons.

* :func:`wilson_interval` -- the 95 % Wilson score interval of a success rate ``s / n`` (it stays
  inside [0, 1] and is not degenerate at 0 or n successes, unlike the normal approximation);
* :func:`mean_interval` -- the mean of a sample with its 95 % interval, chosen by the support of
  the quantity: :func:`t_interval` (Student-t) for a quantity of any sign, and
  :func:`bootstrap_interval` (percentile bootstrap) for one bounded below or above (a deviation, a
  count, a cost of squares, a time, a share);
* :func:`probability_of_improvement` -- the probability that an episode of one controller is
  better than an episode of another, averaged over tasks (budgets), with its 95 % stratified
  bootstrap interval (Agarwal et al., "Deep reinforcement learning at the edge of the statistical
  precipice", NeurIPS 2021, the ``rliable`` library's definition).

Why the percentile bootstrap for a bounded quantity.  The Student-t interval ``mean +- t s /
sqrt(n)`` is symmetric, so on a skewed sample near its bound it leaves the support: collisions
``[0, 0, 0, 0, 100]`` get a lower bound of -35.5.  The alternatives:

* the t-interval clipped at the bound is no interval of the mean: its clipped end is the bound
  whatever the data, and its coverage stays that of a symmetric interval on a skewed sample;
* a log (or logit) transform breaks at the values a count or a deviation does take, 0 (and 1);
* the BCa bootstrap corrects for skew, but its acceleration is a jackknife estimate that at ten
  seeds is noisy, and it is undefined on identical values (NaN, with scipy's warning), which a
  count of 0 in every episode is;
* the percentile bootstrap takes quantiles of the means of resamples.  Each resample's mean lies
  in ``[min, max]`` of the data, so the interval does too, and inside any interval that holds the
  values; it follows the sample's skew (long on the side of the outlier), is defined for any
  sample of two or more values (identical values: the point itself) and, with a fixed seed and
  number of resamples, is reproducible.  Its known cost: at few seeds it is somewhat narrow (the
  resamples' spread is ``sqrt((n - 1) / n)`` of the sample's, and it has no Student-t inflation),
  so at ten seeds it covers a little less than 95 %.

A quantity of any sign keeps the Student-t interval.

>>> [round(v, 3) for v in wilson_interval(19, 20)]
[0.764, 0.991]
>>> wilson_interval(0, 20)[0], wilson_interval(6, 6)[1]
(0.0, 1.0)
>>> [round(v, 3) for v in t_interval([1.0, 2.0, 3.0])]
[2.0, -0.484, 4.484]
>>> [round(v, 3) for v in mean_interval([0.0, 0.0, 0.0, 0.0, 100.0], support=(0.0, None))]
[20.0, 0.0, 60.0]
>>> mean_interval([3.0, 3.0, 3.0], support=(0.0, None))
(3.0, 3.0, 3.0)
>>> probability_of_improvement([[1.0, 2.0]], [[3.0, 4.0]], lower_is_better=True)
(1.0, 1.0, 1.0)
"""

from __future__ import annotations

import math

import numpy as np


#: the normal distribution's 97.5 % quantile, ``scipy.stats.norm.ppf(0.975)``: two-sided 95 %
Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> list[float] | None:
    """``[lower, upper]`` of the Wilson score interval of the rate ``successes / n`` at the normal
    quantile ``z`` (:data:`Z95`: 95 %, scipy's ``binomtest(...).proportion_ci(method="wilson")``);
    None for ``n = 0``."""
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


#: the resamples and seed of :func:`bootstrap_interval` (fixed: the same values, the same interval)
BOOTSTRAP_RESAMPLES = 9999
BOOTSTRAP_SEED = 0


def bootstrap_interval(values: list[float], resamples: int = BOOTSTRAP_RESAMPLES,
                       seed: int = BOOTSTRAP_SEED
                       ) -> tuple[float | None, float | None, float | None]:
    """``(mean, lower, upper)``: the sample mean and the 95 % percentile bootstrap interval of the
    mean (``scipy.stats.bootstrap``, ``resamples`` resamples drawn by
    ``numpy.random.default_rng(seed)``), which lies within ``[min, max]`` of ``values`` (module
    docstring); ``(None, None, None)`` for no values, the bounds None for one."""
    from scipy import stats

    if not values:
        return None, None, None
    mean = float(np.mean(values))
    if len(values) < 2:
        return mean, None, None
    ci = stats.bootstrap((np.asarray(values, dtype=float),), np.mean, n_resamples=resamples,
                         method="percentile", confidence_level=0.95,
                         rng=np.random.default_rng(seed)).confidence_interval
    return mean, min(float(ci.low), mean), max(float(ci.high), mean)


def mean_interval(values: list[float], support: tuple[float | None, float | None] = (None, None)
                  ) -> tuple[float | None, float | None, float | None]:
    """``(mean, lower, upper)`` of ``values``, a quantity whose values lie in ``support``
    (``(lower, upper)``, None: unbounded on that side): :func:`t_interval` where the support is
    unbounded both ways, else :func:`bootstrap_interval`, inside the support (module
    docstring)."""
    if support == (None, None):
        return t_interval(values)
    return bootstrap_interval(values)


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
