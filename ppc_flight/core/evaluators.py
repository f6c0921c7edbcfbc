"""Replicate evaluators: where the rho replicate log-rewards of each SAME iteration are computed.

* :class:`InProcessEvaluator` runs whole blocks of iterations as one compiled numba call, with the
  problem's njit log-reward kernel inlined as a first-class function.
* :class:`PoolEvaluator` keeps a persistent ``multiprocessing`` pool whose workers hold the
  problem (rebuilt from a pickle once); every evaluation writes the replicates into shared memory,
  each worker computes a contiguous slice of rows, and the results come back through shared
  memory.  Only slice bounds travel through the pipes.

Each evaluator owns the kernel's ``memo`` (``problem.new_memo()``, :mod:`ppc_flight.core.model`):
the in-process evaluator one, every pool worker its own, so the problem itself is never written.

Both execute the same :func:`~ppc_flight.core.same_kernels.run_block` source on the same pre-drawn
random numbers, and each replicate row is computed by the same compiled kernel, so both give
bit-identical chains for the same seed (tested).  The in-process evaluator of a problem with an
:class:`~ppc_flight.core.model.Anticipation` also runs ``helper_threads`` helper threads beside
each block, which compute what the chain will ask for next on the other cores; the chain is the
same with any number of helpers (tested).  The benchmark (``ppc-flight bench``) measures
which is faster for a problem: the pool pays a synchronisation per evaluation, which only a heavy
rollout amortises.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import threading
from contextlib import contextmanager
from multiprocessing import shared_memory

import numpy as np

from ppc_flight.core import taskboard
from ppc_flight.core.model import HorizonProblem, check_problem, no_anticipation
from ppc_flight.core.same_kernels import Chain, ControlWalk, Draws, Scratch, Trace, run_block
from ppc_flight.core.specialised import specialised_block
from ppc_flight.errors import ConfigError
from ppc_flight.util.interrupts import spawning_workers
from ppc_flight.util.procpool import MAX_WORKERS

#: Most helper threads of the in-process evaluator.
MAX_HELPER_THREADS = 8


class InProcessEvaluator:
    """Blocks of SAME iterations in one compiled call (no inter-process traffic).

    ``helper_threads`` (0 to :data:`MAX_HELPER_THREADS`) threads run the problem's
    :class:`~ppc_flight.core.model.Anticipation` helper beside each block, if the problem offers
    one (:attr:`anticipation_depth` > 0 then); the results do not depend on their number.
    Without helpers, a problem that offers ``kernel_each`` has the evaluations of each iteration,
    of every chain, gathered into one call (:func:`~ppc_flight.core.same_kernels.run_block_batched`;
    :attr:`batches_iterations`), unless ``batch_iterations`` is False; the results are the same.
    """

    def __init__(self, problem: HorizonProblem, helper_threads: int = 0,
                 batch_iterations: bool = True):
        if isinstance(helper_threads, bool) or not isinstance(helper_threads, (int, np.integer)) \
                or not 0 <= helper_threads <= MAX_HELPER_THREADS:
            raise ConfigError(f"helper_threads = {helper_threads!r} is out of range: allowed "
                              f"[0, {MAX_HELPER_THREADS}]")
        check_problem(problem)
        self.problem = problem
        self._params = problem.params
        self._memo = problem.new_memo()
        offer = getattr(problem, "anticipation", None)
        self._anticipation = offer() if helper_threads and offer is not None else None
        self.helper_threads = int(helper_threads) if self._anticipation is not None else 0
        #: the most guesses :func:`run_block` hands the anticipation kernel (0: none)
        self.anticipation_depth = self._anticipation.depth if self._anticipation else 0
        self._kernel_each = getattr(problem, "kernel_each", None)
        #: whether blocks run as :func:`run_block_batched` (the problem's ``kernel_each``)
        self.batches_iterations = bool(batch_iterations and self._kernel_each is not None
                                       and self._anticipation is None)
        if self.batches_iterations:
            bound = ("run_block_batched", problem.kernel, self._kernel_each)
        else:
            bound = ("run_block", problem.kernel,
                     self._anticipation.kernel if self._anticipation else no_anticipation)
        self._block = specialised_block(*bound)

    def evaluate(self, x0, v, u, out) -> None:
        """``out[b] = log r((x0[b], v[b]), u)``."""
        self.problem.kernel(x0, v, u, self._params, self._memo, out)

    def run_block(self, walk: ControlWalk, chain: Chain, draws: Draws, trace: Trace,
                  scratch: Scratch) -> None:
        """One block of iterations (:func:`~ppc_flight.core.same_kernels.run_block`, or
        :func:`~ppc_flight.core.same_kernels.run_block_batched`, specialised to the problem's
        kernels: :mod:`ppc_flight.core.specialised`), with the helper threads running beside it."""
        if self._anticipation is None:
            self._block(self._params, self._memo, walk, chain, draws, trace, scratch)
            return
        with self._helpers():
            self._block(self._params, self._memo, walk, chain, draws, trace, scratch)

    @contextmanager
    def _helpers(self):
        """Helper threads for the duration of a block; they return when the block ends (their
        tasks left open are computed by whoever asks for them next)."""
        board = self._anticipation.board(self._memo)
        taskboard.set_stop(board, False)
        threads = [threading.Thread(target=self._anticipation.helper, args=(self._params, self._memo),
                                    name=f"ppc-helper-{i}", daemon=True)
                   for i in range(self.helper_threads)]
        for t in threads:
            t.start()
        try:
            yield
        finally:
            taskboard.set_stop(board, True)
            for t in threads:
                t.join()

    def close(self) -> None:
        """Nothing to release; present for symmetry with :class:`PoolEvaluator`."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _shared(shape: tuple, name: str | None = None):
    size = max(int(np.prod(shape)) * 8, 8)
    shm = shared_memory.SharedMemory(name=name, create=name is None, size=size)
    return shm, np.ndarray(shape, dtype=np.float64, buffer=shm.buf)


def _worker(conn, problem: HorizonProblem, names: dict, shapes: dict) -> None:
    """Worker loop: attach the shared blocks and report ready (``None``); then wait for
    ``(start, stop)``, evaluate those rows with the worker's own memo and answer; ``None`` (or the
    parent's end of the pipe closing) stops it.  Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    handles = {k: _shared(shapes[k], names[k]) for k in names}
    shms = {k: h[0] for k, h in handles.items()}
    arr = {k: h[1] for k, h in handles.items()}
    del handles
    kernel, params, memo = problem.kernel, problem.params, problem.new_memo()
    try:
        conn.send(None)
        while True:
            try:
                msg = conn.recv()
            except EOFError:
                break
            if msg is None:
                break
            start, stop = msg
            try:
                kernel(arr["x0"][start:stop], arr["v"][start:stop], arr["u"], params, memo,
                       arr["out"][start:stop])
                conn.send(None)
            except Exception as e:  # reported to the parent, which raises it
                conn.send(repr(e))
    finally:
        arr.clear()
        for shm in shms.values():
            shm.close()


class PoolEvaluator:
    """A persistent pool of ``workers`` processes (1 to :data:`MAX_WORKERS`) evaluating replicate
    log-rewards.

    ``capacity`` is the largest number of replicates evaluated at once (rho_max).  The shared
    blocks are unlinked as soon as every worker has attached them (the mappings stay valid), so a
    killed parent leaves nothing in ``/dev/shm``.  Use as a context manager or call :meth:`close`
    (idempotent).
    """

    def __init__(self, problem: HorizonProblem, workers: int, capacity: int):
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or \
                not 1 <= workers <= MAX_WORKERS:
            raise ConfigError(f"workers = {workers!r} is out of range: allowed [1, {MAX_WORKERS}] "
                              "(pool worker processes)")
        check_problem(problem)
        self.problem = problem
        self.workers = int(workers)
        self.capacity = capacity
        self._conns, self._procs, self._shm, self._arr = [], [], {}, {}
        self._linked = True    # the shared blocks' names exist until _unlink
        shapes = {"x0": (capacity, problem.nx), "v": (capacity, problem.horizon, problem.nv),
                  "u": (problem.horizon, problem.nu), "out": (capacity,)}
        try:
            for k, shape in shapes.items():
                self._shm[k], self._arr[k] = _shared(shape)
            names = {k: shm.name for k, shm in self._shm.items()}
            ctx = mp.get_context("spawn")
            with spawning_workers() as start:
                for _ in range(self.workers):
                    parent, child = ctx.Pipe()
                    proc = ctx.Process(target=_worker, args=(child, problem, names, shapes),
                                       daemon=True)
                    start(proc)
                    child.close()
                    self._conns.append(parent)
                    self._procs.append(proc)
            for conn, proc in zip(self._conns, self._procs):
                try:
                    conn.recv()
                except (EOFError, OSError):
                    proc.join(timeout=5)
                    raise RuntimeError(f"a pool worker failed to start (exit code {proc.exitcode})"
                                       ) from None
            self._unlink()
        except BaseException:
            self.close()
            raise

    def _unlink(self) -> None:
        if self._linked:
            for shm in self._shm.values():
                shm.unlink()
            self._linked = False

    def evaluate(self, x0, v, u, out) -> None:
        """``out[b] = log r((x0[b], v[b]), u)`` for ``B <= capacity`` rows, split over the workers
        (each with its own copy of the problem's params and its own memo)."""
        n = x0.shape[0]
        if n > self.capacity:
            raise ValueError(f"{n} replicates exceed the pool capacity {self.capacity}")
        a = self._arr
        a["x0"][:n] = x0
        a["v"][:n] = v
        a["u"][...] = u
        bounds = np.linspace(0, n, min(self.workers, n) + 1).astype(int)
        busy = []
        for conn, start, stop in zip(self._conns, bounds[:-1], bounds[1:]):
            conn.send((int(start), int(stop)))
            busy.append(conn)
        errors = [msg for msg in (conn.recv() for conn in busy) if msg is not None]
        if errors:
            raise RuntimeError(f"replicate evaluation failed in a worker: {errors[0]}")
        out[:] = a["out"][:n]

    #: the pool runs no helper threads, and evaluates one set of replicates at a time
    anticipation_depth = 0
    batches_iterations = False

    def _as_kernel(self, x0, v, u, params, memo, out) -> None:
        """:meth:`evaluate` with the kernel's signature, for ``run_block.py_func`` (``params`` and
        ``memo`` are the workers' own)."""
        self.evaluate(x0, v, u, out)

    def run_block(self, walk: ControlWalk, chain: Chain, draws: Draws, trace: Trace,
                  scratch: Scratch) -> None:
        """One block of iterations, interpreted, every evaluation split over the workers."""
        run_block.py_func(self._as_kernel, None, None, None, walk, chain, draws, trace, scratch)

    def close(self) -> None:
        """Stop the workers and release the shared memory; a second call does nothing."""
        for conn in self._conns:
            try:
                conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for proc in self._procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
                proc.join()
        for conn in self._conns:
            conn.close()
        self._arr = {}
        for shm in self._shm.values():
            shm.close()
        self._unlink()
        self._conns, self._procs, self._shm = [], [], {}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
