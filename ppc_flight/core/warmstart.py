"""Warm starts of the control trajectory between receding horizons (paper Sections 5.1.1, 5.2.1).

After applying ``u*[0]``, the next horizon starts from ``u*`` shifted by one control interval, with
the freed last entry either zero (car up the hill) or a repeat of the last entry (F-16).
``u`` is ``(N, nu)``.

>>> import numpy as np
>>> shift_repeat_last(np.array([[1.], [2.], [3.]])).ravel().tolist()
[2.0, 3.0, 3.0]
"""

from __future__ import annotations

import numpy as np


def shift_append_zero(u: np.ndarray) -> np.ndarray:
    """``(u[1], ..., u[N-1], 0)``; ``u`` is ``(N, nu)``."""
    return np.concatenate([u[1:], np.zeros_like(u[:1])])


def shift_repeat_last(u: np.ndarray) -> np.ndarray:
    """``(u[1], ..., u[N-1], u[N-1])``; ``u`` is ``(N, nu)``."""
    return np.concatenate([u[1:], u[-1:]])


WARM_STARTS = {"zero": shift_append_zero, "repeat": shift_repeat_last}
