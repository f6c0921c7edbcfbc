"""The car-up-the-hill experiment over seeds: resumable, parallel over seeds, with a summary.

``run_experiment(cfg, seeds, workers, out)`` writes into ``out``:

* ``config.json`` -- the full configuration (a re-run into the same folder must use the same one);
* ``dp.json`` -- the DP reference (first-horizon optimum, minimum time), computed once;
* ``runs.jsonl`` -- one record per seed, appended as each finishes (a re-run skips finished seeds);
* ``summary.json`` -- the aggregate (rewritten atomically after every seed);
* ``fig2_log_reward.png``, ``fig3_trajectory.png``.

Seeds are independent (:func:`ppc_flight.carhill.episode.run_seed`), so results do not depend on
the number of worker processes.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import sys
from pathlib import Path

import numpy as np

from ppc_flight.carhill import dp
from ppc_flight.carhill.config import CarHillConfig
from ppc_flight.carhill.episode import run_seed
from ppc_flight.carhill.figures import figure2, figure3
from ppc_flight.util.validation import to_dict
from ppc_flight.errors import PPCInputError
from ppc_flight.util.io import JsonLines, write_json_atomic
from ppc_flight.util.progress import Progress


def dp_reference(cfg: CarHillConfig) -> dict:
    nz, nzd, levels = cfg.experiment.dp_lattice
    h = dp.horizon_optimum(cfg, cells=(nz, nzd), levels=levels)
    t = dp.minimum_time(cfg, cells=(nz, nzd), levels=levels)
    return {"lattice": [nz, nzd, levels], "first_horizon_log_reward": h.value,
            "first_horizon_u": h.u[:, 0].tolist(), "first_horizon_states": h.states.tolist(),
            "min_time_s": t.value, "min_time_u": t.u[:, 0].tolist(),
            "min_time_states": t.states.tolist()}


def _median(values):
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def summarise(cfg: CarHillConfig, records: list[dict], ref: dict) -> dict:
    """The aggregate of ``summary.json`` (fields documented in the README)."""
    records = sorted(records, key=lambda r: r["seed"])
    dp_value = ref["first_horizon_log_reward"]
    tol = cfg.experiment.optimal_rel_tol
    first = [r["first_plan_log_reward_det"] for r in records]
    det = [r["det_first_horizon"]["log_reward"] for r in records]

    def rate(values):
        return float(np.mean([v >= dp_value - tol * abs(dp_value) for v in values])) if values else None

    return {
        "config": cfg.name,
        "seeds": [r["seed"] for r in records],
        "success_rate": float(np.mean([r["success"] for r in records])) if records else None,
        "reached_goal_rate": float(np.mean([r["time_to_goal_s"] is not None for r in records]))
        if records else None,
        "first_horizon_optimal_rate": rate(first),
        "optimal_rel_tol": tol,
        "dp_first_horizon_log_reward": dp_value,
        "median_first_horizon_log_reward": _median(first),
        "det_first_horizon_optimal_rate": rate(det),
        "median_det_first_horizon_log_reward": _median(det),
        "first_horizon_s": _median([r["first_horizon_s"] for r in records]),
        "det_first_horizon_s": _median([r["det_first_horizon"]["wall_s"] for r in records]),
        "median_step_ms": _median([r["median_step_ms"] for r in records]),
        "realtime_factor_later": (_median([r["median_step_ms"] for r in records]) or 0.0)
        / (1e3 * cfg.model.control_interval_s),
        "episode_s": _median([r["episode_s"] for r in records]),
        "acceptance_control": _median([r["acceptance_control"] for r in records]),
        "acceptance_state": _median([r["acceptance_state"] for r in records]),
        "median_time_to_goal_s": _median([r["time_to_goal_s"] for r in records]),
        "dp_min_time_s": ref["min_time_s"],
        "dp_lattice": ref["lattice"],
        "steps": cfg.experiment.steps,
        "sampler": cfg.planner.same.sampler,
    }


def _check_out_dir(out: Path, cfg: CarHillConfig) -> None:
    cfg_file = out / "config.json"
    if cfg_file.exists():
        try:
            previous = json.loads(cfg_file.read_text())
        except json.JSONDecodeError:
            raise PPCInputError(f"{cfg_file} is corrupt; remove it or choose another --out") from None
        if previous != to_dict(cfg):
            raise PPCInputError(f"--out {out} holds runs of a different configuration; choose "
                                "another folder or remove it")
    else:
        write_json_atomic(cfg_file, to_dict(cfg))


def run_experiment(cfg: CarHillConfig, seeds: list[int], workers: int, out: str | Path, *,
                   progress: bool = True) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _check_out_dir(out, cfg)
    ref_file = out / "dp.json"
    if ref_file.exists():
        ref = json.loads(ref_file.read_text())
    else:
        if progress:
            print(f"carhill[{cfg.name}]: computing the DP reference on a "
                  f"{cfg.experiment.dp_lattice} lattice ...", flush=True, file=sys.stderr)
        ref = dp_reference(cfg)
        write_json_atomic(ref_file, ref)
    log = JsonLines(out / "runs.jsonl")
    records = [r for r in log.read() if r["seed"] in set(seeds)]
    done = {r["seed"] for r in records}
    todo = [s for s in seeds if s not in done]
    bar = Progress(len(seeds), f"carhill[{cfg.name}]", enabled=progress)
    bar.done = len(done)

    def finished(record):
        log.append(record)
        records.append(record)
        write_json_atomic(out / "summary.json", summarise(cfg, records, ref))
        bar.update(1, f"seed {record['seed']}: success={record['success']} "
                      f"first horizon {record['first_horizon_s']:.1f}s")

    if workers > 1 and len(todo) > 1:
        with mp.get_context("spawn").Pool(min(workers, len(todo))) as pool:
            for record in pool.imap_unordered(_run_seed_star, [(cfg, s) for s in todo]):
                finished(record)
    else:
        for s in todo:
            finished(run_seed(cfg, s))
    summary = summarise(cfg, records, ref)
    write_json_atomic(out / "summary.json", summary)
    figure2(sorted(records, key=lambda r: r["seed"])[0], ref, out / "fig2_log_reward.png")
    figure3(cfg, sorted(records, key=lambda r: r["seed"]), out / "fig3_trajectory.png")
    return summary


def _run_seed_star(args):
    return run_seed(*args)
