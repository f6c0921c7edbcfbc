"""A pool of spawned worker processes that talk to the parent over Pipes only.

Unlike :class:`multiprocessing.Pool` (whose queues hold named POSIX semaphores that a SIGKILL leaves
behind in ``/dev/shm``), nothing here outlives the processes: each worker owns one end of a
:func:`multiprocessing.Pipe` (a socket pair), receives ``(function, args)`` and sends back the
result.  Interrupts are the parent's business:

* workers ignore SIGINT (a terminal's Ctrl-C reaches the whole process group), from their very
  start (:func:`~ppc_flight.util.interrupts.spawning_workers`: a Ctrl-C while they start is
  raised in the parent afterwards);
* leaving the ``with`` block on an exception (KeyboardInterrupt included) terminates the workers;
* a worker whose parent died (SIGKILL) exits within a second (it polls its parent's pid).

Tasks go to idle workers (:meth:`ProcessPool.submit`) or to every worker
(:meth:`ProcessPool.broadcast`); results come back as they finish (:meth:`ProcessPool.results`),
in any order.  :func:`run_all` runs a list of tasks on as many workers as there are tasks, or in
this process when that is one (no process to start, no kernels to compile twice).  An exception in a
worker is raised in the parent, chained to a :class:`WorkerError` with the worker's traceback.

>>> with ProcessPool(1) as pool:
...     pool.submit(pow, 2, 10)
...     list(pool.results())
[1024]
"""

from __future__ import annotations

import collections
import multiprocessing as mp
import os
import signal
import threading
import time
import traceback
from multiprocessing.connection import wait
from typing import Any, Callable, Iterator

from ppc_flight.util.interrupts import spawning_workers

#: the largest pool of worker processes, everywhere (``--workers``, ``--pool-workers``, the pool
#: evaluator's ``planner.pool_workers``): each holds its own interpreter and compiled kernels
MAX_WORKERS = 64

#: seconds between a worker's checks that its parent is alive
_PARENT_POLL_S = 0.5


class WorkerError(Exception):
    """The traceback of an exception raised in a worker (the ``__cause__`` of the re-raised one)."""


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(_PARENT_POLL_S)
    os._exit(1)


def _serve(conn, parent_pid: int) -> None:
    """Worker loop: ``(fn, args)`` -> ``("ok", result)`` or ``("error", exc, traceback)``;
    ``None`` or a closed pipe ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        fn, args = task
        try:
            reply = ("ok", fn(*args))
        except Exception as e:
            reply = ("error", e, traceback.format_exc())
        try:
            conn.send(reply)
        except (BrokenPipeError, OSError):
            return
        except Exception:  # the result or the exception does not pickle
            conn.send(("error", RuntimeError(f"{fn.__name__} returned or raised an object that "
                                             "cannot be sent to the parent"), reply[-1]))


class ProcessPool:
    """``workers`` spawned processes (1 to :data:`MAX_WORKERS`); use as a context manager."""

    def __init__(self, workers: int):
        if not 1 <= workers <= MAX_WORKERS:
            raise ValueError(f"workers = {workers} is out of range: allowed [1, {MAX_WORKERS}]")
        ctx = mp.get_context("spawn")
        self._queue: collections.deque = collections.deque()
        self._procs: dict = {}     # parent end of the pipe -> process
        self._pending: dict = {}   # parent end of the pipe -> tasks sent, not yet answered
        try:
            with spawning_workers() as start:
                for _ in range(workers):
                    parent, child = ctx.Pipe()
                    proc = ctx.Process(target=_serve, args=(child, os.getpid()), daemon=False)
                    start(proc)
                    child.close()
                    self._procs[parent] = proc
                    self._pending[parent] = 0
        except BaseException:
            self.terminate()
            raise

    def submit(self, fn: Callable, *args: Any) -> None:
        """Queue ``fn(*args)`` for the next idle worker (``fn`` importable by name, arguments
        picklable)."""
        self._queue.append((fn, args))
        self._dispatch()

    def broadcast(self, fn: Callable, *args: Any) -> None:
        """Run ``fn(*args)`` once in every worker, after the task it is running (e.g. compiling
        kernels); the arguments should be small: they wait in the pipe."""
        for conn in self._procs:
            conn.send((fn, args))
            self._pending[conn] += 1

    def _dispatch(self) -> None:
        for conn, pending in self._pending.items():
            if not self._queue:
                return
            if pending == 0:
                conn.send(self._queue.popleft())
                self._pending[conn] = 1

    def results(self) -> Iterator[Any]:
        """The results of every submitted and broadcast task, as they finish."""
        while busy := [conn for conn, pending in self._pending.items() if pending]:
            for conn in wait(busy):
                try:
                    reply = conn.recv()
                except (EOFError, OSError):
                    proc = self._procs[conn]
                    proc.join(timeout=1.0)
                    raise RuntimeError(f"worker process {proc.pid} died (exit code "
                                       f"{proc.exitcode})") from None
                self._pending[conn] -= 1
                self._dispatch()
                if reply[0] == "error":
                    raise reply[1] from WorkerError(reply[2])
                yield reply[1]

    def close(self) -> None:
        """Stop the workers after their current task (terminate those that do not stop)."""
        for conn in self._procs:
            try:
                conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for proc in self._procs.values():
            proc.join(timeout=5.0)
        self.terminate()

    def terminate(self) -> None:
        """Kill the workers now (SIGTERM, then SIGKILL) and release the pipes."""
        for proc in self._procs.values():
            if proc.is_alive():
                proc.terminate()
        for proc in self._procs.values():
            proc.join(timeout=2.0)
            if proc.is_alive():  # pragma: no cover - a worker stuck in uninterruptible I/O
                proc.kill()
                proc.join()
        for conn in self._procs:
            conn.close()
        self._procs, self._pending = {}, {}
        self._queue.clear()

    def __enter__(self) -> "ProcessPool":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.terminate()


def run_all(tasks: list[tuple[Callable, tuple]], workers: int) -> Iterator[Any]:
    """The results of ``tasks`` (``(fn, args)`` pairs), as they finish: on a :class:`ProcessPool`
    of ``min(workers, len(tasks))`` processes, or in this process, in order, when that is one."""
    n = min(workers, len(tasks))
    if n <= 1:
        for fn, args in tasks:
            yield fn(*args)
        return
    with ProcessPool(n) as pool:
        for fn, args in tasks:
            pool.submit(fn, *args)
        yield from pool.results()
