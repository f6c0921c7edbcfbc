"""Sizes bounded by what fits the machine: estimate memory before allocating it.

:func:`check_fits` turns an estimate (bytes per unit x units) into a clear error, before any long
work starts, when it exceeds the share of the available memory one allocation may take::

    check_fits("--seeds", 10**9, bytes_each=60_000)   # raises PPCInputError naming the bound

The available memory is ``MemAvailable`` of ``/proc/meminfo`` (Linux), else the physical memory.
"""

from __future__ import annotations

import os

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


def check_fits(name: str, value: int | float, bytes_each: float, *, lo: int | float = 1,
               fixed_bytes: float = 0.0, what: str = "") -> None:
    """Raise :class:`PPCInputError` when ``value`` units of ``bytes_each`` bytes (plus
    ``fixed_bytes``) do not fit in half the available memory; the message names ``name``, the
    value, the estimate and the allowed range on this machine."""
    need = float(value) * bytes_each + fixed_bytes
    if need <= SHARE * available_bytes():
        return
    hi = max_units(bytes_each, fixed_bytes)
    detail = f" for {what}" if what else ""
    raise PPCInputError(f"{name} = {value!r} is out of range: it needs ~{human_bytes(need)}{detail}, "
                        f"more than this machine can spare ({human_bytes(SHARE * available_bytes())}); "
                        f"allowed [{lo}, {hi}] here")
