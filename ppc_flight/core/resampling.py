"""Resampling schemes and the effective sample size (paper Section 2, Step 1).

Given normalised weights ``w`` (shape ``(I,)``) each scheme returns ``I`` ancestor indices whose
expected offspring counts are ``I * w`` (unbiasedness; tested).  Systematic resampling uses one
uniform, multinomial uses ``I`` independent draws.

>>> import numpy as np
>>> systematic(np.array([0.5, 0.5, 0.0, 0.0]), np.random.default_rng(0))
array([0, 0, 1, 1])
"""

from __future__ import annotations

import numpy as np


def normalise_log_weights(log_w: np.ndarray) -> np.ndarray:
    """``exp(log_w)`` normalised to sum 1, computed stably; ``log_w`` is ``(I,)``.

    All ``-inf`` weights (every particle impossible) are a degenerate filter: ValueError.
    """
    m = np.max(log_w)
    if not np.isfinite(m):
        raise ValueError("all particle weights are zero (or NaN): the filter has collapsed")
    w = np.exp(log_w - m)
    return w / w.sum()


def effective_sample_size(w: np.ndarray) -> float:
    """ESS = 1 / sum(w_i^2) for normalised weights ``w`` ``(I,)``; between 1 and I."""
    return float(1.0 / np.sum(w * w))


def systematic(w: np.ndarray, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Systematic resampling: positions ``(U + i) / n``, ``U ~ U[0, 1)``; returns ``(n,)`` indices."""
    n = w.shape[0] if n is None else n
    positions = (rng.random() + np.arange(n)) / n
    cdf = np.cumsum(w)
    cdf[-1] = 1.0
    return np.searchsorted(cdf, positions, side="right")


def multinomial(w: np.ndarray, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Multinomial resampling: ``n`` i.i.d. draws from ``w``; returns ``(n,)`` indices."""
    n = w.shape[0] if n is None else n
    cdf = np.cumsum(w)
    cdf[-1] = 1.0
    return np.searchsorted(cdf, rng.random(n), side="right")


SCHEMES = {"systematic": systematic, "multinomial": multinomial}
