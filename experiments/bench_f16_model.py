"""Benchmark of the Stevens-Lewis F-16 model: derivative throughput and planning-rollout time.

Measures, on one pinned core, in one run (so the ratios compare like with like):

* derivative evaluations per second at B = 64 for the compiled batch kernel, the public
  ``derivative()`` (with its Python overhead), and a straightforward vectorised-numpy
  implementation of the same function (``tests/f16_numpy_reference.py``; also at B = 4096,
  where numpy amortises its per-call overhead);
* one planning rollout, 16 control intervals x 16 RK4 steps of 0.02 s, for B = 1 and B = 40,
  through ``simulate()`` and through the kernel ``rollout_into``.

Times are the best of several repeats (the machine is shared).  Writes JSON to stdout and, with
``--out DIR``, to ``DIR/bench_f16_model.json``.

    .venv/bin/python experiments/bench_f16_model.py [--out DIR] [--repeats 5]
"""

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.trim import trim_level

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from f16_numpy_reference import xdot_numpy  # noqa: E402

REALTIME_ROLLOUT_S = 80e-6  # ~4000 MCMC iterations per 0.32 s horizon


def best_time(fn, repeats: int, min_s: float = 0.2) -> float:
    """Best per-call time of ``fn`` over ``repeats`` blocks of at least ``min_s`` seconds."""
    fn()
    n = 1
    while True:  # calibrate the block length
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        if time.perf_counter() - t0 > min_s / 4:
            break
        n *= 2
    n = max(1, int(n * min_s / max(time.perf_counter() - t0, 1e-9)))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="directory for bench_f16_model.json")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

    rng = np.random.default_rng(np.random.SeedSequence(2024))
    trim = trim_level(502.0, 0.0)
    model = sl.model_vector()

    def batch(b):
        x = np.tile(trim.x, (b, 1))
        x[:, [sl.ALPHA, sl.BETA, sl.P, sl.Q, sl.R]] += rng.normal(0.0, 0.05, (b, 5))
        u = trim.u + rng.normal(0.0, [0.02, 1.0, 1.0, 1.0], (b, 4))
        return x, u

    x64, u64 = batch(64)
    out64 = np.empty_like(x64)
    assert np.allclose(sl.derivative(x64, u64), xdot_numpy(x64, u64), rtol=1e-10, atol=1e-9)
    t_kernel = best_time(lambda: sl._xdot_batch(x64, u64, model, out64), args.repeats)
    t_public = best_time(lambda: sl.derivative(x64, u64), args.repeats)
    t_numpy = best_time(lambda: xdot_numpy(x64, u64), args.repeats)
    x4k, u4k = batch(4096)
    t_numpy_4k = best_time(lambda: xdot_numpy(x4k, u4k), args.repeats)

    rollouts = {}
    for b in (1, 40):
        x0, _ = batch(b)
        u = trim.u + rng.normal(0.0, [0.02, 1.0, 1.0, 1.0], (b, 16, 4))
        out = np.empty((b, 17, sl.NX))
        t_sim = best_time(lambda: sl.simulate(x0, u, dt=0.02, steps_per_control=16), args.repeats)
        t_ker = best_time(lambda: sl.rollout_into(x0, u, model, 0.02, 16, False, sl.U_MIN,
                                                  sl.U_MAX, out), args.repeats)
        rollouts[f"B{b}"] = {"simulate_s": t_sim, "kernel_s": t_ker,
                             "derivative_evals": b * 16 * 16 * 4,
                             "ns_per_derivative_in_rollout": t_ker / (b * 16 * 16 * 4) * 1e9}

    result = {
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "cores_used": 1, "numpy": np.__version__},
        "derivative_B64": {
            "kernel_evals_per_s": 64 / t_kernel,
            "public_derivative_evals_per_s": 64 / t_public,
            "numpy_reference_evals_per_s": 64 / t_numpy,
            "numpy_reference_B4096_evals_per_s": 4096 / t_numpy_4k,
            "ratio_kernel_to_numpy_B64": t_numpy / t_kernel,
            "ratio_public_to_numpy_B64": t_numpy / t_public,
            "ratio_kernel_B64_to_numpy_B4096_per_eval": (t_numpy_4k / 4096) / (t_kernel / 64),
        },
        "rollout_16x16": rollouts,
        "targets": {
            "derivative_1e6_per_s_met": 64 / t_kernel >= 1e6,
            "rollout_B1_le_1ms_met": rollouts["B1"]["simulate_s"] <= 1e-3,
            "rollout_B40_le_20ms_met": rollouts["B40"]["simulate_s"] <= 20e-3,
            "realtime_rollout_s": REALTIME_ROLLOUT_S,
            "realtime_factor_B1": rollouts["B1"]["kernel_s"] / REALTIME_ROLLOUT_S,
        },
    }
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench_f16_model.json").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
