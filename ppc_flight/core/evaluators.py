"""Replicate evaluators: where the rho replicate log-rewards of each SAME iteration are computed.

* :class:`InProcessEvaluator` runs whole blocks of iterations as one compiled numba call, with the
  problem's njit log-reward kernel inlined as a first-class function.
* :class:`PoolEvaluator` keeps a persistent ``multiprocessing`` pool whose workers hold the
  problem (rebuilt from a pickle once); every evaluation writes the replicates into shared memory,
  each worker computes a contiguous slice of rows, and the results come back through shared
  memory.  Only slice bounds travel through the pipes.

Both execute the same :func:`~ppc_flight.core.same_kernels.run_block` source on the same pre-drawn
random numbers, and each replicate row is computed by the same compiled kernel, so both give
bit-identical chains for the same seed (tested).  The benchmark (``ppc-flight bench``) measures
which is faster for a problem: the pool pays a synchronisation per evaluation, which only a heavy
rollout amortises.
"""

from __future__ import annotations

import multiprocessing as mp
from multiprocessing import shared_memory

import numpy as np

from ppc_flight.core.model import HorizonProblem
from ppc_flight.core.same_kernels import run_block


class InProcessEvaluator:
    """Blocks of SAME iterations in one compiled call (no inter-process traffic)."""

    def __init__(self, problem: HorizonProblem):
        self.problem = problem

    def evaluate(self, x0, v, u, params, out) -> None:
        """``out[b] = log r((x0[b], v[b]), u)``."""
        self.problem.kernel(x0, v, u, params, out)

    def run_block(self, *arrays) -> None:
        run_block(self.problem.kernel, *arrays)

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
    """Worker loop: wait for ``(start, stop)``, evaluate those rows, answer; ``None`` stops it."""
    handles = {k: _shared(shapes[k], names[k]) for k in names}
    shms = {k: h[0] for k, h in handles.items()}
    arr = {k: h[1] for k, h in handles.items()}
    del handles
    kernel, params = problem.kernel, problem.params
    try:
        while True:
            msg = conn.recv()
            if msg is None:
                break
            start, stop = msg
            try:
                kernel(arr["x0"][start:stop], arr["v"][start:stop], arr["u"], params,
                       arr["out"][start:stop])
                conn.send(None)
            except Exception as e:  # reported to the parent, which raises it
                conn.send(repr(e))
    finally:
        arr.clear()
        for shm in shms.values():
            shm.close()


class PoolEvaluator:
    """A persistent pool of ``workers`` processes evaluating replicate log-rewards.

    ``capacity`` is the largest number of replicates evaluated at once (rho_max).  Use as a context
    manager or call :meth:`close`.
    """

    def __init__(self, problem: HorizonProblem, workers: int, capacity: int):
        if workers < 1:
            raise ValueError(f"workers = {workers} must be >= 1")
        self.problem = problem
        self.workers = workers
        self.capacity = capacity
        shapes = {"x0": (capacity, problem.nx), "v": (capacity, problem.horizon, problem.nv),
                  "u": (problem.horizon, problem.nu), "out": (capacity,)}
        handles = {k: _shared(s) for k, s in shapes.items()}
        self._shm = {k: h[0] for k, h in handles.items()}
        self._arr = {k: h[1] for k, h in handles.items()}
        del handles
        names = {k: shm.name for k, shm in self._shm.items()}
        ctx = mp.get_context("spawn")
        self._conns, self._procs = [], []
        for _ in range(workers):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(child, problem, names, shapes), daemon=True)
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)

    def evaluate(self, x0, v, u, params, out) -> None:
        """``out[b] = log r((x0[b], v[b]), u)`` for ``B <= capacity`` rows, split over the workers."""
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

    def run_block(self, *arrays) -> None:
        run_block.py_func(self.evaluate, *arrays)

    def close(self) -> None:
        for conn in self._conns:
            try:
                conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for proc in self._procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
        self._arr = {}
        for shm in self._shm.values():
            shm.close()
            shm.unlink()
        self._conns, self._procs, self._shm = [], [], {}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
