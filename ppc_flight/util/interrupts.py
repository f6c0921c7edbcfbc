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
def spawning_workers() -> Iterator[Callable[[object], None]]:
    """Spawn worker processes within this block with the yielded ``start(process)``: each starts
    with SIGINT ignored (a disposition that survives exec, so not even a worker's start-up sees a
    Ctrl-C sent to the process group), ignored in the parent only across that process's fork and
    exec.  Elsewhere in the block SIGINT is recorded and raised as KeyboardInterrupt when the block
    ends, so a Ctrl-C while the workers start is not lost (only one within a fork-exec call itself,
    a few ms, is discarded: the parent's disposition is what the child inherits, for every
    thread).  Outside the main thread it changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield lambda process: process.start()
        return
    # the spawn start method launches multiprocessing's resource tracker on first use: launch it
    # first, outside the ignoring window
    resource_tracker.ensure_running()
    pending = []

    def record(signum, frame):
        pending.append(signum)

    def start(process) -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            process.start()
        finally:
            signal.signal(signal.SIGINT, record)

    previous = signal.signal(signal.SIGINT, record)
    try:
        yield start
    finally:
        signal.signal(signal.SIGINT, previous)
    if pending and previous is signal.default_int_handler:
        raise KeyboardInterrupt


def interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` is, or was caused by, a KeyboardInterrupt (numba's SystemError wrapping)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
