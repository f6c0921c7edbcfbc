"""Sizes bounded by what fits the machine: estimate memory before allocating it.

:func:`check_fits` turns an estimate (bytes per unit x units) into a clear error, before any long
work starts, when it exceeds the share of the available memory one allocation may take::

    check_fits("--seeds", 10**9, bytes_each=60_000)   # raises PPCInputError naming the bound

:func:`check_spacing` does the same for a grid spacing, a sampling interval or a step, whose memory
grows as the value shrinks: it finds the smallest value that fits by bisection on the caller's
estimate ``bytes_at(value)``, which must decrease as the value grows.

>>> check_spacing("dt_s", 0.5, lambda dt: 8.0 * 100.0 / dt, hi=10.0)   # 1.6 kB: fits

The available memory is ``MemAvailable`` of ``/proc/meminfo`` (Linux), else the physical memory.
"""

from __future__ import annotations

import math
import os
from typing import Callable

from ppc_flight.errors import PPCInputError

#: the share of the available memory that one sized allocation may claim
SHARE = 0.5


def available_bytes() -> int:
    """Memory available to new allocations now (bytes)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - exotic platforms
        return 8 * 1024 ** 3


def human_bytes(n: float) -> str:
    """``1.5e9`` -> ``'1.4 GiB'``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024.0 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024.0
    return f"{n:.1f} PiB"  # pragma: no cover


def max_units(bytes_each: float, fixed_bytes: float = 0.0) -> int:
    """The largest count of units of ``bytes_each`` that fits beside ``fixed_bytes``."""
    return max(int((SHARE * available_bytes() - fixed_bytes) // max(bytes_each, 1.0)), 0)


def _refuse(name: str, value, need: float, allowed: str, what: str) -> PPCInputError:
    detail = f" for {what}" if what else ""
    return PPCInputError(f"{name} = {value!r} is out of range: it needs ~{human_bytes(need)}{detail}, "
                         f"more than this machine can spare ({human_bytes(SHARE * available_bytes())}); "
                         f"allowed {allowed} here")


def check_fits(name: str, value: int | float, bytes_each: float, *, lo: int | float = 1,
               fixed_bytes: float = 0.0, what: str = "") -> None:
    """Raise :class:`PPCInputError` when ``value`` units of ``bytes_each`` bytes (plus
    ``fixed_bytes``) do not fit in half the available memory; the message names ``name``, the
    value, the estimate and the allowed range on this machine."""
    need = float(value) * bytes_each + fixed_bytes
    if need > SHARE * available_bytes():
        raise _refuse(name, value, need, f"[{lo}, {max_units(bytes_each, fixed_bytes)}]", what)


def check_spacing(name: str, value: float, bytes_at: Callable[[float], float], *, hi: float,
                  what: str = "") -> None:
    """Raise :class:`PPCInputError` when ``bytes_at(value)`` does not fit in half the available
    memory; the message names ``name``, the value, the estimate and the smallest allowed value
    on this machine (the range up to ``hi``)."""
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
    raise _refuse(name, value, need, f"[{top:.3g}, {hi:g}]", what)
