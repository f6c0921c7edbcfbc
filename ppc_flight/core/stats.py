"""Confidence intervals of what an experiment reports over seeds: rates and means.

* :func:`wilson_interval` -- the 95 % Wilson score interval of a success rate ``s / n`` (it stays
  inside [0, 1] and is not degenerate at 0 or n successes, unlike the normal approximation);
* :func:`t_interval` -- the mean of a sample with the 95 % Student-t interval of the mean.

>>> [round(v, 3) for v in wilson_interval(19, 20)]
[0.764, 0.991]
>>> wilson_interval(0, 20)[0], wilson_interval(6, 6)[1]
(0.0, 1.0)
>>> [round(v, 3) for v in t_interval([1.0, 2.0, 3.0])]
[2.0, -0.484, 4.484]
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
