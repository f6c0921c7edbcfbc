"""Benchmark of the JSBSim plant: create + trim time and stepping speed at dt = 1/120 s.

``python experiments/bench_plant.py --out DIR`` writes ``DIR/bench_plant.json``.  For each aircraft
(``f16``, ``f16sl``): the median and max wall time of ``F16Plant(...)`` (load + initial condition +
trim + frame fit; after one warm-up so that numba's cache and JSBSim's file reads are warm), and the
stepping speed of :meth:`F16Plant.hold` over ``--seconds`` of simulated flight, including every
per-step wrapper task (actuators, terrain feed, state read-out, status check, log row), as steps/s
and as a multiple of real time; next to it, in the same run, bare ``FGFDMExec.run()`` on the same
trimmed aircraft (the ratio is the wrapper's cost).  Targets: >= 200x real time,
create + trim <= 50 ms.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import jsbsim
import numpy as np

from ppc_flight.aircraft.jsbsim_plant import F16Plant, InitialCondition, PlantConfig
from ppc_flight.terrain.dem import Terrain


def bench(aircraft: str, terrain, seconds: float, repeats: int) -> dict:
    ic = InitialCondition(east_m=terrain.x0_m + 20_000.0, north_m=terrain.y0_m + 5_000.0,
                          agl_m=50.0, psi_deg=0.0)
    cfg = PlantConfig(aircraft=aircraft)
    F16Plant(cfg, terrain, ic, np.random.default_rng(0))   # warm-up
    create = []
    for k in range(repeats):
        t0 = time.perf_counter()
        plant = F16Plant(cfg, terrain, ic, np.random.default_rng(k))
        create.append(time.perf_counter() - t0)
    n_holds = round(seconds / 0.32)
    t0 = time.perf_counter()
    for _ in range(n_holds):
        plant.hold(plant.trim.u, 0.32)
    wall = time.perf_counter() - t0
    steps = plant.log().data.shape[0] - 1
    bare = F16Plant(cfg, terrain, ic, np.random.default_rng(0))._fdm
    t0 = time.perf_counter()
    for _ in range(steps):
        bare.run()
    wall_bare = time.perf_counter() - t0
    return {"create_trim_ms_median": 1e3 * statistics.median(create),
            "create_trim_ms_max": 1e3 * max(create), "repeats": repeats,
            "steps": steps, "status": plant.status.value,
            "plant_steps_per_s": steps / wall, "plant_x_real_time": plant.t_s / wall,
            "bare_jsbsim_steps_per_s": steps / wall_bare,
            "wrapper_us_per_step": 1e6 * (wall / steps - wall_bare / steps),
            "plant_over_bare_time_ratio": wall / wall_bare}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, type=Path, help="output directory")
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated flight per aircraft, s")
    ap.add_argument("--repeats", type=int, default=20, help="create + trim repetitions")
    args = ap.parse_args(argv)
    jsbsim.FGJSBBase().debug_lvl = 0
    terrain = Terrain.from_array(np.full((121, 81), 150.0), dx_m=500.0)
    result = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                          "jsbsim": jsbsim.__version__},
              "dt_s": PlantConfig().dt_s, "seconds": args.seconds,
              "targets": {"plant_x_real_time_min": 200.0, "create_trim_ms_max": 50.0}}
    for aircraft in ("f16", "f16sl"):
        result[aircraft] = bench(aircraft, terrain, args.seconds, args.repeats)
        print(aircraft, json.dumps(result[aircraft], indent=1))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_plant.json").write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
