"""The car-up-the-hill experiment over seeds: resumable, parallel over seeds, with a summary.

``run_experiment(cfg, seeds, workers, out)`` writes into ``out``:

* ``config.json`` -- the full configuration (a re-run into the same folder must use the same one);
* ``dp.json`` -- the DP reference (first-horizon optimum, minimum time), computed once;
* ``runs.jsonl`` -- one record per seed, appended as each finishes (a re-run skips finished seeds);
* ``summary.json`` -- the aggregate (rewritten atomically after every seed);
* ``fig2_log_reward.png``, ``fig3_trajectory.png``.

Seeds are independent (:func:`ppc_flight.carhill.episode.run_seed`), so results do not depend on
the number of worker processes.  All compiled work (the DP, the seeds) runs in worker processes
(:class:`~ppc_flight.util.procpool.ProcessPool`): the parent only waits on pipes and writes
results, so Ctrl-C or a kill at any moment loses at most the seeds in progress, and a re-run with
the same ``out`` resumes.  Each worker first runs a tiny episode, compiling the kernels (on a first
run only; numba caches them on disk), so that the progress bar's rate and ETA measure real seeds.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ppc_flight.carhill import dp
from ppc_flight.carhill.config import CarHillConfig, with_overrides
from ppc_flight.carhill.episode import TRACE_STRIDE, run_seed
from ppc_flight.carhill.figures import figure2, figure3
from ppc_flight.core.stats import wilson_interval
from ppc_flight.errors import PPCInputError
from ppc_flight.util.io import JsonLines, read_json, write_json_atomic
from ppc_flight.util.procpool import ProcessPool
from ppc_flight.util.progress import Progress
from ppc_flight.util.validation import to_dict

#: memory of one number of a record held by the parent (a Python float in a list, bytes)
_FLOAT_BYTES = 32


def dp_reference(cfg: CarHillConfig) -> dict:
    nz, nzd, levels = cfg.experiment.dp_lattice
    h = dp.horizon_optimum(cfg, cells=(nz, nzd), levels=levels)
    t = dp.minimum_time(cfg, cells=(nz, nzd), levels=levels)
    return {"lattice": [nz, nzd, levels], "first_horizon_log_reward": h.value,
            "first_horizon_u": h.u[:, 0].tolist(), "first_horizon_states": h.states.tolist(),
            "min_time_s": t.value, "min_time_u": t.u[:, 0].tolist(),
            "min_time_states": t.states.tolist()}


def record_bytes(cfg: CarHillConfig, steps: int | None = None) -> float:
    """Estimated memory of one seed's ``runs.jsonl`` record held for the summary (bytes), for
    ``steps`` control steps (default: the configuration's); linear in ``steps``."""
    steps = cfg.experiment.steps if steps is None else steps
    per_step = 3 + 2 * cfg.model.substeps                 # states, fine states, control
    fixed = 64 + 2 * cfg.planner.horizon + 3 * cfg.planner.iterations_first / TRACE_STRIDE
    return _FLOAT_BYTES * (fixed + per_step * steps)


def warm_up(cfg: CarHillConfig) -> None:
    """A two-step episode with few iterations: compiles (or loads from numba's cache) every kernel
    a seed of ``cfg`` runs."""
    run_seed(with_overrides(cfg, steps=2, iterations_first=64, iterations_later=16), 0)


def _median(values):
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def summarise(cfg: CarHillConfig, records: list[dict], ref: dict) -> dict:
    """The aggregate of ``summary.json`` (fields documented in the carhill guide of the docs)."""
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
        "success_rate_ci95": wilson_interval(sum(r["success"] for r in records), len(records)),
        "trapped_in_valley_rate": float(np.mean([r["trapped_in_valley"] for r in records]))
        if records else None,
        "median_plan_jitter": _median([r["plan_jitter"] for r in records]),
        "fig2_fraction_neg_inf": _median([r["trace_fraction_neg_inf"] for r in records]),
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
        "u0": cfg.planner.u0,
        "hold_s": cfg.experiment.hold_s,
    }


def _check_out_dir(out: Path, cfg: CarHillConfig) -> None:
    cfg_file = out / "config.json"
    if cfg_file.exists():
        if read_json(cfg_file) != to_dict(cfg):
            raise PPCInputError(f"--out {out} holds runs of a different configuration; choose "
                                "another folder or remove it")
    else:
        write_json_atomic(cfg_file, to_dict(cfg))


def _read_records(log: JsonLines, seeds: list[int]) -> list[dict]:
    """The finished records of ``seeds`` in ``log`` (a damaged one is a one-line error)."""
    wanted, records = set(seeds), []
    for number, record in enumerate(log.read(), start=1):
        if not isinstance(record.get("seed"), int):
            raise PPCInputError(f"{log.path} record {number} is corrupt (no seed); remove it or "
                                "the file")
        if record["seed"] in wanted:
            records.append(record)
    return records


def run_experiment(cfg: CarHillConfig, seeds: list[int], workers: int, out: str | Path, *,
                   progress: bool = True) -> dict:
    """Run ``seeds`` on ``workers`` processes into the folder ``out`` (resuming what it holds);
    returns the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _check_out_dir(out, cfg)
    ref_file = out / "dp.json"
    ref = read_json(ref_file) if ref_file.exists() else None
    if ref is not None and not (isinstance(ref, dict) and "first_horizon_log_reward" in ref):
        raise PPCInputError(f"{ref_file} is corrupt (not a DP reference); remove it")
    log = JsonLines(out / "runs.jsonl")
    records = _read_records(log, seeds)
    done = {r["seed"] for r in records}
    todo = [s for s in seeds if s not in done]
    label = f"carhill[{cfg.name}]"
    if ref is None or todo:
        if progress:
            dp_text = (f" and computing the DP reference on a {cfg.experiment.dp_lattice} lattice"
                       if ref is None else "")
            print(f"{label}: loading the kernels (compiled on a first run){dp_text} ...",
                  flush=True, file=sys.stderr)
        n_workers = min(workers, max(len(todo), 1))
        with ProcessPool(n_workers) as pool:
            if ref is None:
                pool.submit(dp_reference, cfg)
            if todo:
                pool.broadcast(warm_up, cfg)
            for result in pool.results():
                if result is not None:
                    ref = result
                    write_json_atomic(ref_file, ref)
            with Progress(len(seeds), label, enabled=progress, initial=len(done)) as bar:
                for s in todo:
                    pool.submit(run_seed, cfg, s)
                for record in pool.results():
                    log.append(record)
                    records.append(record)
                    write_json_atomic(out / "summary.json", summarise(cfg, records, ref))
                    bar.update(1, f"seed {record['seed']}: success={record['success']} "
                                  f"first horizon {record['first_horizon_s']:.1f}s")
    summary = summarise(cfg, records, ref)
    write_json_atomic(out / "summary.json", summary)
    ordered = sorted(records, key=lambda r: r["seed"])
    figure2(ordered[0], ref, out / "fig2_log_reward.png")
    figure3(cfg, ordered, out / "fig3_trajectory.png")
    return summary
