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

**A user's kernel is keyed by the user's sources too.**  A kernel defined outside the package (a
user's problem, or a block :mod:`ppc_flight.core.specialised` generates around it) is cached in
the same folder, but the stamp numba keeps in its index beside the kernel's own file is joined by
:func:`user_digest`: a digest of the sources of every module of the user's that the kernel can
reach.  Those are found from the kernel's module by following the numba kernels among its
globals (``from a import f``) and among the globals of the modules it imports (``import a`` and
``a.f()``) to the modules that define them, and on from those, leaving out ``ppc_flight``'s own
(the folder covers them).  Each module found stands for its whole top-level package, every
``*.py`` file under it, or for its own file where it is in no package, so a constant imported
from a sibling module of the package is covered as well as a kernel.  An edit of any of those
files makes numba find the index stale and compile again in place (nothing accumulates).  Not
followed: what a module binds after the kernel is defined, constants imported from another
package, and implementations registered with ``numba.extending`` elsewhere.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import sys
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from types import ModuleType

import numba
from numba import njit
from numba.core.caching import CompileResultCacheImpl, FunctionCache, UserProvidedCacheLocator
from numba.core.dispatcher import Dispatcher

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


def _in_package(module_name: str) -> bool:
    return module_name == "ppc_flight" or module_name.startswith("ppc_flight.")


def _root_digest(root: str) -> str:
    """The digest of one source root: a package folder's ``*.py`` files, or one file."""
    path = Path(root)
    if path.is_dir():
        return source_digest(path)
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def _roots(module: ModuleType) -> list[str]:
    """Where ``module``'s sources are: the folders of its top-level package, or its own file."""
    name = module.__spec__.name if getattr(module, "__spec__", None) else module.__name__
    top = sys.modules.get(name.partition(".")[0], module)
    if hasattr(top, "__path__"):
        return [p for p in top.__path__ if os.path.isdir(p)]
    try:
        source = inspect.getsourcefile(module)
    except TypeError:                 # a built-in module: no source of its own
        source = None
    return [source] if source and os.path.isfile(source) else []


def _kernels_in(module: ModuleType):
    """The numba kernels among ``module``'s globals and those of the modules among them."""
    for value in list(vars(module).values()):
        if isinstance(value, ModuleType):
            yield from (v for v in list(vars(value).values()) if isinstance(v, Dispatcher))
        elif isinstance(value, Dispatcher):
            yield value


def user_digest(function) -> str:
    """16 hex digits of SHA-256 over the user's sources that ``function``, a kernel's Python
    function, can reach (module docstring); no sources give the digest of nothing."""
    seen, pending, roots = set(), [function.__module__], set()
    while pending:
        name = pending.pop()
        if name in seen or _in_package(name) or name not in sys.modules:
            continue
        seen.add(name)
        module = sys.modules[name]
        roots.update(_roots(module))
        pending.extend(k.py_func.__module__ for k in _kernels_in(module))
    digest = hashlib.sha256()
    for root in sorted(roots):
        digest.update(f"{root}\0{_root_digest(root)}\0".encode())
    return digest.hexdigest()[:16]


class _UserSourcesLocator(UserProvidedCacheLocator):
    """numba's locator under ``numba.config.CACHE_DIR`` whose source stamp is the kernel's file's
    and :func:`user_digest`'s together."""

    def __init__(self, py_func, py_file):
        super().__init__(py_func, py_file)
        self._user_digest = user_digest(py_func)

    def get_source_stamp(self):
        return super().get_source_stamp(), self._user_digest


class _UserSourcesImpl(CompileResultCacheImpl):
    # numba's own locators after it, for a kernel without a source file (a notebook's cell)
    _locator_classes = [_UserSourcesLocator, *CompileResultCacheImpl._locator_classes]


class _UserSourcesCache(FunctionCache):
    _impl_class = _UserSourcesImpl


def kernel(function=None, /, **options):
    """``@kernel`` or ``@kernel(inline="always", nogil=True, ...)``: ``njit`` with
    :data:`KERNEL_OPTIONS`, which ``options`` may override (``cache=False``); a cached kernel
    defined outside the package is keyed by the user's sources too (module docstring)."""
    merged = {**KERNEL_OPTIONS, **options}

    def compile_with(function):
        if not merged["cache"] or _in_package(function.__module__):
            return njit(**merged)(function)
        dispatcher = njit(**{**merged, "cache": False})(function)
        dispatcher._cache = _UserSourcesCache(dispatcher.py_func)  # numba's enable_caching()
        return dispatcher

    return compile_with if function is None else compile_with(function)
