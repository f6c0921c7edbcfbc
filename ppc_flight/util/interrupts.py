"""Ctrl-C around compiled (numba) code.

Python runs a SIGINT handler between bytecodes, and numba's dispatcher calls back into Python
(unpickling constants, boxing results) from C code that does not expect an exception: a
KeyboardInterrupt raised there surfaces as ``SystemError: ... returned a result with an exception
set``.  Two remedies:

* :func:`deferred_interrupts` records a SIGINT during a compiled phase instead of raising it, and
  raises KeyboardInterrupt at the next safe point: a call of the yielded ``checkpoint`` between
  compiled calls, or the end of the block;
* :func:`interrupted` recognises the SystemError whose chain holds a KeyboardInterrupt, for code
  outside our control (the command dispatcher treats it as the interrupt it is).

Long compiled work is better run in worker processes (:mod:`ppc_flight.util.procpool`), where the
parent waits in plain Python and an interrupt ends it at once.  :func:`spawning_workers` starts
such workers with SIGINT ignored (the parent's Ctrl-C is the parent's to handle) without losing a
Ctrl-C that arrives while they start.

>>> with deferred_interrupts() as checkpoint:
...     checkpoint()        # no SIGINT arrived: nothing happens
"""

from __future__ import annotations

import contextlib
import signal
import threading
from multiprocessing import resource_tracker
from typing import Callable, Iterator


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[Callable[[], None]]:
    """Within the block SIGINT is recorded; ``checkpoint()`` (and the block's end) raise
    KeyboardInterrupt if one arrived.  Outside the main thread, or where SIGINT is not Python's
    default handler (ignored, or another handler), it changes nothing."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield lambda: None
        return
    pending = []

    def record(signum, frame):
        pending.append(signum)

    def checkpoint():
        if pending:
            pending.clear()
            raise KeyboardInterrupt

    signal.signal(signal.SIGINT, record)
    try:
        yield checkpoint
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    checkpoint()


@contextlib.contextmanager
def spawning_workers() -> Iterator[None]:
    """Spawn worker processes within this block: they start with SIGINT ignored (a disposition
    that survives exec, so not even their start-up sees a Ctrl-C sent to the process group).  In
    the parent SIGINT is blocked meanwhile, so one that arrives is held, not discarded, and raised
    as KeyboardInterrupt as the block ends (Linux never discards a blocked signal, even an
    ignored one; a process-directed signal goes to a thread that does not block it, so the parent
    should have no other threads: :mod:`ppc_flight.util.progress` keeps tqdm's monitor thread
    off).  Outside the main thread it changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    # the spawn start method launches multiprocessing's resource tracker on first use, and that
    # unblocks SIGINT in the parent: launch it before blocking
    resource_tracker.ensure_running()
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` is, or was caused by, a KeyboardInterrupt (numba's SystemError wrapping)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
