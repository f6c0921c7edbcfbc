"""How the numeric kernels are compiled: :func:`kernel` is numba's ``njit`` with the disk cache and
IEEE division (``error_model="numpy"``).

numba's default error model checks every floating-point division for a zero divisor, to raise
``ZeroDivisionError`` as Python would.  That check is a branch to an exception path at each
division: it keeps LLVM from vectorising a loop that divides (the car-up-the-hill replicate loop)
and from scheduling the Stevens-Lewis derivative's eleven divisions freely (README, *Towards real
time* and *Performance*: an F-16 nominal rollout 1.24x faster, the car's 40-replicate horizon
kernel 1.6x, the same numbers).  With ``"numpy"`` a division is the plain IEEE operation: the
same number wherever the divisor is not zero (so every result is bit-identical: the identity
tests compare the kernels with and without it), and inf or NaN where it is (no kernel here divides
by a quantity that can be zero in a valid state; a NaN log-reward is handled by the samplers'
NaN rule instead of an exception inside a compiled loop).  Integer division by zero gives 0; the
kernels divide integers only by sizes and counts >= 1.
"""

from __future__ import annotations

from numba import njit

#: the options every kernel shares
KERNEL_OPTIONS = {"cache": True, "error_model": "numpy"}


def kernel(function=None, /, **options):
    """``@kernel`` or ``@kernel(inline="always", nogil=True, ...)``: ``njit`` with
    :data:`KERNEL_OPTIONS`, which ``options`` may override (``cache=False``)."""
    compile_with = njit(**{**KERNEL_OPTIONS, **options})
    return compile_with if function is None else compile_with(function)
