"""Benchmark of the F-16 terrain-following planner: structure-exploiting vs general replicate
evaluation, in-process vs pool evaluators, and the effect of the structure path's atmosphere
approximation.  Writes ``DIR/bench_f16_planner.json``; all ratios come from one run.

    python experiments/bench_f16_planner.py --out DIR [--iterations 4000] [--workers 2]
                                            [--only-realtime] [--step-scales 0.5,0.7,1,1.4]

``realtime``: for each configuration of :data:`REALTIME_CONFIGS` the per-horizon time,
its speed-up over the baseline and its realtime factor (horizon time / 0.32 s control interval),
the log-reward the plan reaches (scored by the reference model; mean over 3 seeds) and the
chain's log-reward at each quarter of the iterations.  ``step_scale`` (with ``--step-scales``): the
log-reward reached with the random-walk step scaled, after 3000 and 4000 iterations.

Setting: the Jacksboro default route, the aircraft trimmed at 600 km/h on the reference start
(the planner model's own trim), the shipped configuration; one "later" horizon = ``--iterations``
SAME iterations with rho +1 every 500 (rho reaches 8 at 4000).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ppc_flight.core.evaluators import InProcessEvaluator, PoolEvaluator
from ppc_flight.core.filter import ParticleFilter, PriorMixture
from ppc_flight.core.model import log_reward
from ppc_flight.core.planner import Replicates
from ppc_flight.core.same import SamePlanner
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.trim import trim_level
from ppc_flight.terrain_following.flight import build_problem
from ppc_flight.aircraft.frames import LocalFrame
from ppc_flight.aircraft.jsbsim_plant import PlantConfig
from ppc_flight.terrain_following.config import load_config
from ppc_flight.terrain_following.filter import OptimalProposal, state_space
from ppc_flight.terrain_following.state import NAV, mismatch_prior_mean, planner_state
from ppc_flight.terrain.jacksboro import DEFAULT_ROUTE
from ppc_flight.terrain.reference import ReferenceConfig, make_reference
from ppc_flight.terrain.route import terrain_for_route


def _setup(cfg):
    terrain = terrain_for_route("jacksboro", None, DEFAULT_ROUTE[0], DEFAULT_ROUTE[1], 2000.0)
    ref, _ = make_reference(terrain, DEFAULT_ROUTE[0], DEFAULT_ROUTE[1], ReferenceConfig())
    e0, n0 = float(ref.east_m[0]), float(ref.north_m[0])
    frame = LocalFrame(terrain, 0.5 * (e0 + ref.east_m[-1]), 0.5 * (n0 + ref.north_m[-1]),
                       origin_east_m=e0, origin_north_m=n0)
    trim = trim_level(cfg.flight.speed_kmh / 3.6 / 0.3048, float(ref.alt_m[0]) / 0.3048)
    x_sl = trim.x.copy()
    x_sl[sl.PN] = x_sl[sl.PE] = 0.0
    x_sl[sl.PSI] = float(ref.heading_rad[0])
    x = planner_state(x_sl, trim.u[sl.ELEVATOR:], 0.0, mismatch_prior_mean(cfg, "f16"), np.zeros(3))
    return terrain, ref, frame, x, trim.u


def _problem(cfg, setup, replicates, plant="f16"):
    terrain, ref, frame, _, _ = setup
    c = replace(cfg, model=replace(cfg.model, replicates=replicates))
    return build_problem(c, terrain, ref, frame, PlantConfig(aircraft=plant))


def _kernel_times(problem, x0, u_trim, rho, repeats=200):
    rng = np.random.default_rng(0)
    x = np.tile(x0, (rho, 1))
    x[:, NAV] += rng.normal(0.0, 2.4, (rho, 3))
    v = problem.sample_disturbances(rho, rng)
    u = np.tile(u_trim, (problem.horizon, 1))
    memo = problem.new_memo()
    log_reward(problem, x, v, u, memo)
    t = time.perf_counter()
    for i in range(repeats):          # a new u every call: memo misses
        u[0, sl.ELEVATOR] = u_trim[sl.ELEVATOR] + 1e-9 * (i + 1)
        log_reward(problem, x, v, u, memo)
    miss = (time.perf_counter() - t) / repeats
    t = time.perf_counter()
    for _ in range(repeats):
        log_reward(problem, x, v, u, memo)
    hit = (time.perf_counter() - t) / repeats
    return miss, hit


def _plan(problem, x0, u_trim, evaluator, rho, seed=0):
    model = state_space(problem, x0, "f16")
    pf = ParticleFilter(model, problem.config.planner.particles, proposal=OptimalProposal(model))
    rng = np.random.default_rng(seed)
    post = pf.initialise(x0, rng)
    planner = SamePlanner(problem, model, problem.config.planner.same, evaluator, rho)
    t = time.perf_counter()
    state, diag = planner.run(np.tile(u_trim, (problem.horizon, 1)),
                              Replicates(post, PriorMixture(model)), x0, rng)
    return time.perf_counter() - t, state, diag


#: the real-time configurations, each a set of ``model`` fields over the shipped ones
#: and the evaluator's helper threads; the first is the baseline of the speed-up ratios, the
#: third the shipped settings
REALTIME_CONFIGS = {
    "baseline": ({"reuse_prefix": False, "dt_s": 0.02, "far_dt_s": 0.0}, 0),
    "prefix_reuse": ({"reuse_prefix": True, "dt_s": 0.02, "far_dt_s": 0.0}, 0),
    "prefix_reuse_helper_thread": ({"reuse_prefix": True, "dt_s": 0.02, "far_dt_s": 0.0}, 1),
    "prefix_reuse_rk4_0.04s": ({"reuse_prefix": True, "dt_s": 0.04, "far_dt_s": 0.0}, 0),
    "prefix_reuse_helper_thread_far_0.04s_from_12": (
        {"reuse_prefix": True, "dt_s": 0.02, "far_dt_s": 0.04, "far_from": 12}, 1),
}


def _reference(cfg, setup):
    """The reference model (general path, RK4 at 0.02 s throughout, live atmosphere) and the
    400 fixed replicates ``(xs, vs)`` that score a plan's log-reward exactly."""
    x0 = setup[3]
    reference = _problem(replace(cfg, model=replace(cfg.model, dt_s=0.02, far_dt_s=0.0)), setup,
                         "general")
    rng = np.random.default_rng(11)
    xs = np.tile(x0, (400, 1))
    xs[:, NAV] += rng.normal(0.0, 2.4, (400, 3))
    return reference, xs, reference.sample_disturbances(400, rng)


def _step_scales(cfg, setup, scales, iterations=(3000, 4000), seeds: int = 4) -> dict:
    """Fewer, better iterations? The log-reward reached (scored as in :func:`_realtime`) after
    each of ``iterations`` with the random-walk step (``planner.same.step_size``) scaled by each
    of ``scales``, for seeds ``0 .. seeds - 1`` (no helper: the chain is the same with any)."""
    x0, u_trim = setup[3], setup[4]
    reference, xs, vs = _reference(cfg, setup)
    out = {}
    for scale in scales:
        same = replace(cfg.planner.same,
                       step_size=tuple(scale * s for s in cfg.planner.same.step_size))
        c = replace(cfg, planner=replace(cfg.planner, same=same))
        problem = _problem(c, setup, "structure")
        evaluator = InProcessEvaluator(problem, 0)
        for n in iterations:
            rho = c.planner.later_schedule.rho_sequence(n)
            plans = [_plan(problem, x0, u_trim, evaluator, rho, seed) for seed in range(seeds)]
            reached = [float(np.mean(log_reward(reference, xs, vs, state.u)))
                       for _, state, _ in plans]
            out[f"{scale:g}x_{n}"] = {
                "step_scale": scale, "iterations": n,
                "log_reward_reached_exact": float(np.mean(reached)),
                "log_reward_reached_exact_per_seed": reached,
                "acceptance_control": float(np.mean([d.acceptance_control for _, _, d in plans]))}
    return out


def _realtime(cfg, setup, rho, repeats: int = 3) -> dict:
    """Per-horizon time (median of ``repeats`` horizons, planned with seeds 0, 1, ...) and the
    log-reward reached by each configuration of :data:`REALTIME_CONFIGS`.  "Reached" is scored
    exactly: the plan's mean log-reward over 400 replicates under the reference model (general
    path, RK4 at 0.02 s, live atmosphere), so a cheaper model's own optimism does not count,
    averaged over the seeds (one seed's plan scatters by several units: a single horizon does
    not rank configurations); ``model_error`` is the configuration's horizon log-reward minus
    the reference model's on the same plans and replicates."""
    x0, u_trim = setup[3], setup[4]
    reference, xs, vs = _reference(cfg, setup)
    out = {}
    for name, (fields, helpers) in REALTIME_CONFIGS.items():
        c = replace(cfg, model=replace(cfg.model, **fields))
        problem = _problem(c, setup, "structure")
        evaluator = InProcessEvaluator(problem, helpers)
        _plan(problem, x0, u_trim, evaluator, rho[:50])          # compile
        runs = [_plan(problem, x0, u_trim, evaluator, rho, seed) for seed in range(repeats)]
        walls = sorted(r[0] for r in runs)
        own_model = _problem(c, setup, "general")
        exact = np.array([log_reward(reference, xs, vs, state.u) for _, state, _ in runs])
        own = np.array([log_reward(own_model, xs, vs, state.u) for _, state, _ in runs])
        quarter = rho.size // 4
        out[name] = {
            "model": fields, "helper_threads": helpers, "horizon_s": walls[len(walls) // 2],
            "horizon_s_all": walls,
            "log_reward_reached_exact": float(np.mean(exact)),
            "log_reward_reached_exact_per_seed": np.mean(exact, axis=1).tolist(),
            "chain_log_reward_at": {str(i): float(np.mean([d.log_reward_chain[i - 1]
                                                           for _, _, d in runs]))
                                    for i in (quarter, 2 * quarter, 3 * quarter, rho.size)},
            "model_error_mean": float(np.mean(own - exact)),
            "model_error_abs_max": float(np.max(np.abs(own - exact))),
            "acceptance_control": float(np.mean([d.acceptance_control for _, _, d in runs])),
        }
    base = out["baseline"]["horizon_s"]
    for name, r in out.items():
        r["speedup_vs_baseline"] = base / r["horizon_s"]
        r["realtime_factor_horizon"] = r["horizon_s"] / cfg.model.control_interval_s
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--iterations", type=int, default=4000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only-realtime", action="store_true",
                    help="only the real-time configurations")
    ap.add_argument("--step-scales", default="",
                    help="comma-separated factors of the random-walk step, e.g. 0.5,1,1.4: the "
                         "log-reward reached after 3000 and 4000 iterations, 4 seeds each")
    args = ap.parse_args()
    try:
        scales = [float(v) for v in args.step_scales.split(",") if v.strip()]
    except ValueError:
        ap.error(f"--step-scales = {args.step_scales!r}: expected comma-separated numbers")
    if any(not 0.0 < v <= 10.0 for v in scales):
        ap.error(f"--step-scales = {args.step_scales!r} is out of range: allowed (0, 10]")
    cfg = load_config()
    # planning cost does not depend on the filter: plan with the mismatch at its prior mean
    cfg = replace(cfg, mismatch=replace(cfg.mismatch, estimate=False))
    setup = _setup(cfg)
    x0, u_trim = setup[3], setup[4]
    rho = cfg.planner.later_schedule.rho_sequence(args.iterations)
    result = {"iterations": args.iterations, "rho_max": int(rho.max()), "workers": args.workers,
              "cpu_count": os.cpu_count(), "load_average": list(os.getloadavg()),
              "kernel_ms": {}, "horizon_s": {}}
    result["realtime"] = _realtime(cfg, setup, rho)
    if scales:
        result["step_scale"] = _step_scales(cfg, setup, scales)
    if args.only_realtime:
        _write(args.out, result)
        return
    problems = {rep: _problem(cfg, setup, rep) for rep in ("structure", "general")}
    for rep, problem in problems.items():
        for r in (1, 4, 8):
            miss, hit = _kernel_times(problem, x0, u_trim, r, repeats=200 if rep == "structure" else 40)
            result["kernel_ms"][f"{rep}_rho{r}"] = {"new_u": 1e3 * miss, "repeated_u": 1e3 * hit}
    plans = {}
    warm = rho[:50]     # compile / load the numba caches (and start the pool) before timing
    for rep, problem in problems.items():
        inproc = InProcessEvaluator(problem)
        _plan(problem, x0, u_trim, inproc, warm)
        wall, state, diag = _plan(problem, x0, u_trim, inproc, rho)
        result["horizon_s"][f"inprocess_{rep}"] = wall
        plans[rep] = (state, diag)
        with PoolEvaluator(problem, args.workers, int(rho.max())) as pool:
            _plan(problem, x0, u_trim, pool, warm)
            wall, _, _ = _plan(problem, x0, u_trim, pool, rho)
        result["horizon_s"][f"pool{args.workers}_{rep}"] = wall
    h = result["horizon_s"]
    base = h["inprocess_general"]
    result["speedup_vs_inprocess_general"] = {k: base / v for k, v in h.items()}
    result["default_choice"] = min(h, key=h.get)
    # the atmosphere approximation: both plans scored by the general (exact) kernel
    general = problems["general"]
    rng = np.random.default_rng(9)
    xs = np.tile(x0, (400, 1))
    xs[:, NAV] += rng.normal(0.0, 2.4, (400, 3))
    vs = general.sample_disturbances(400, rng)
    ls = log_reward(problems["structure"], xs, vs, plans["structure"][0].u)
    lg = log_reward(general, xs, vs, plans["structure"][0].u)
    result["approximation"] = {
        "replicate_log_reward_abs_diff_mean": float(np.mean(np.abs(ls - lg))),
        "replicate_log_reward_abs_diff_max": float(np.max(np.abs(ls - lg))),
        "replicate_log_reward_mean_general": float(np.mean(lg)),
        "plan_structure_expected_log_reward_exact": float(np.mean(lg)),
        "plan_general_expected_log_reward_exact": float(np.mean(
            log_reward(general, xs, vs, plans["general"][0].u))),
        "plan_max_abs_control_diff": np.abs(plans["structure"][0].u - plans["general"][0].u
                                            ).max(axis=0).tolist(),
        "acceptance_control": {k: float(d.acceptance_control) for k, (_, d) in plans.items()},
    }
    _write(args.out, result)


def _write(folder: str, result: dict) -> None:
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_f16_planner.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
