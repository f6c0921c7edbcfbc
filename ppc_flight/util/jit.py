"""How the numeric kernels are compiled: :func:`kernel` is numba's ``njit`` with the disk cache and
IEEE division (``error_model="numpy"``).

numba's default error model checks every floating-point division for a zero divisor, to raise
``ZeroDivisionError`` as Python would.  That check is a branch to an exception path at each
division: it keeps LLVM from vectorising a loop that divides (the car-up-the-hill replicate loop)
and from scheduling the Stevens-Lewis derivative's eleven divisions freely (an F-16 nominal
rollout about 1.2x faster, the car's 40-replicate horizon kernel about 1.6x, the same numbers).  With ``"numpy"`` a division is the plain IEEE operation: the
same number wherever the divisor is not zero (so every result is bit-identical: the identity
tests compare the kernels with and without it), and inf or NaN where it is (no kernel here divides
by a quantity that can be zero in a valid state; a NaN log-reward is handled by the samplers'
NaN rule instead of an exception inside a compiled loop).  Integer division by zero gives 0; the
kernels divide integers only by sizes and counts >= 1.

**The disk cache is keyed by the whole package's source.**  numba invalidates a cached kernel
only when the file that defines it changes, not when a kernel it calls or inlines from another
module does: an edit of the rollout would leave the reward kernel that inlines it running the old
rollout from the cache.  So every kernel's cache lives in a folder named by a digest of all of
``ppc_flight``'s Python sources (:func:`cache_folder`), under ``$NUMBA_CACHE_DIR`` if it is set,
else ``$XDG_CACHE_HOME/ppc-flight/numba`` (``~/.cache/ppc-flight/numba``): any change of the
package compiles afresh, and processes of the same installation share the kernels.
"""

from __future__ import annotations

import hashlib
import os
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

import numba
from numba import njit

#: the options every kernel shares
KERNEL_OPTIONS = {"cache": True, "error_model": "numpy"}

#: the installed package, whose sources key the cache
PACKAGE_ROOT = resources.files("ppc_flight")


def _sources(folder: Traversable, prefix: str = ""):
    """``(relative path, file)`` of every ``*.py`` file under ``folder``."""
    for entry in folder.iterdir():
        if entry.is_dir():
            yield from _sources(entry, f"{prefix}{entry.name}/")
        elif entry.name.endswith(".py"):
            yield prefix + entry.name, entry


def source_digest(root: Traversable = PACKAGE_ROOT) -> str:
    """16 hex digits of SHA-256 over every ``*.py`` file under ``root`` (relative path and bytes,
    in sorted order)."""
    digest = hashlib.sha256()
    for name, entry in sorted(_sources(root), key=lambda item: item[0]):
        digest.update(name.encode() + b"\0" + entry.read_bytes())
    return digest.hexdigest()[:16]


def cache_folder(root: Traversable = PACKAGE_ROOT) -> Path:
    """The kernels' cache folder for the sources under ``root`` (module docstring)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "ppc-flight", "numba")
    return Path(base) / source_digest(root)


# numba reads the folder when a kernel is decorated, so it is set before any kernel exists
numba.config.CACHE_DIR = str(cache_folder())


def kernel(function=None, /, **options):
    """``@kernel`` or ``@kernel(inline="always", nogil=True, ...)``: ``njit`` with
    :data:`KERNEL_OPTIONS`, which ``options`` may override (``cache=False``)."""
    compile_with = njit(**{**KERNEL_OPTIONS, **options})
    return compile_with if function is None else compile_with(function)
