"""Memory bounds for spacings and steps, whose memory grows as the value shrinks.

:func:`ppc_flight.util.memory.check_fits` bounds counts (memory proportional to the value); a grid
spacing, a sampling interval or a lateral step needs the opposite: the smallest value that fits.
:func:`check_spacing` finds it by bisection on the caller's estimate ``bytes_at(value)``, which must
decrease as the value grows.

>>> check_spacing("dt_s", 0.5, lambda dt: 8.0 * 100.0 / dt, hi=10.0)   # 1.6 kB: fits
"""

from __future__ import annotations

import math
from typing import Callable

from ppc_flight.errors import PPCInputError
from ppc_flight.util.memory import SHARE, available_bytes, human_bytes


def check_spacing(name: str, value: float, bytes_at: Callable[[float], float], *, hi: float,
                  what: str = "") -> None:
    """Raise PPCInputError when ``bytes_at(value)`` exceeds the share of the available memory one
    allocation may take; the message names ``name``, the value, the estimate and the smallest
    allowed value on this machine (the range up to ``hi``)."""
    budget = SHARE * available_bytes()
    need = bytes_at(value)
    if need <= budget:
        return
    lo, top = value, hi
    if bytes_at(top) > budget:
        lo = top
    else:
        for _ in range(60):  # bisection on log(value): the estimate decreases with the value
            mid = math.sqrt(lo * top) if lo > 0.0 else 0.5 * top
            lo, top = (mid, top) if bytes_at(mid) > budget else (lo, mid)
    detail = f" for {what}" if what else ""
    raise PPCInputError(f"{name} = {value!r} is out of range: it needs ~{human_bytes(need)}{detail}, "
                        f"more than this machine can spare ({human_bytes(budget)}); "
                        f"allowed [{top:.3g}, {hi:g}] here")
