"""The comparison experiment: every controller, every compute budget, the same seeds; resumable.

``run_comparison(adapter, spec, out)`` writes into ``out``:

* ``compare_config.json`` -- what the runs belong to (problem, configuration, baseline settings,
  the first-horizon factor); a re-run into the same folder must match it;
* ``calibration.json`` -- per controller and budget, the knob chosen by the measured calibration
  (:mod:`ppc_flight.baselines.budget`), computed once: a re-run uses the same knobs;
* ``runs.jsonl`` -- one record per (controller, budget, seed), appended as each finishes (a re-run
  skips finished ones);
* ``compare.json`` -- per controller and budget: the knob, the measured compute per control step
  (median and p95 over the later steps of all episodes, the median first step) and the problem's
  metrics (``adapter.metrics``); rewritten atomically after every episode, with ``compare.md`` (the
  table);
* ``compare.png`` -- quality (``adapter.quality_key``) against the median compute per step, one
  line per controller, log x axis.

``adapter`` is a problem's picklable comparison object (:class:`ppc_flight.carhill.compare.
CarHillComparison`, :class:`ppc_flight.terrain_following.compare.F16Comparison`): ``episode(name,
units, seed) -> record``, ``measure(name, units) -> seconds per later step``, ``metrics(records)``,
``columns``, ``quality_key``/``quality_label``.  Calibrations run one at a time (a single timed
process), then the episodes run on ``workers`` processes; all compute is measured in the same run,
on the same machine, so ratios between controllers are what the numbers mean.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ppc_flight.baselines.budget import Calibration, calibrate
from ppc_flight.baselines.registry import CONTROLLERS
from ppc_flight.errors import PPCInputError
from ppc_flight.util.io import JsonLines, atomic_file, read_json, write_json_atomic
from ppc_flight.util.procpool import ProcessPool
from ppc_flight.util.progress import Progress


@dataclass(frozen=True)
class ComparisonSpec:
    """The controllers, budgets (ms per control step) and seeds of a comparison; ``fingerprint``
    is the JSON-ready description of everything else the runs depend on."""

    controllers: tuple[str, ...]
    budgets_ms: tuple[float, ...]
    seeds: tuple[int, ...]
    fingerprint: dict


def cell_key(name: str, budget_ms: float) -> str:
    """The key of a controller at a budget, e.g. ``"mppi@20"``."""
    return f"{name}@{budget_ms:g}"


def calibrate_controller(adapter, name: str, budget_ms: float) -> dict:
    """The calibration of controller ``name`` to ``budget_ms`` (run in a worker)."""
    spec = CONTROLLERS[name]
    cal = calibrate(lambda n: adapter.measure(name, n), budget_ms / 1e3,
                    min_units=spec.min_units, max_units=spec.max_units)
    return {"key": cell_key(name, budget_ms), **cal.to_json()}


def run_episode(adapter, name: str, budget_ms: float, units: int, seed: int) -> dict:
    """One episode's record, tagged with its controller, budget and knob (run in a worker)."""
    record = adapter.episode(name, units, seed)
    return {"controller": name, "budget_ms": budget_ms, "units": units, **record}


def _quantile(values: list[float], q: float) -> float | None:
    return float(np.quantile(values, q)) if values else None


def summarise(adapter, spec: ComparisonSpec, calibrations: dict, records: list[dict]) -> dict:
    """``compare.json`` (module docstring)."""
    rows = []
    for name in spec.controllers:
        for budget in spec.budgets_ms:
            key = cell_key(name, budget)
            mine = sorted((r for r in records if r["controller"] == name
                           and r["budget_ms"] == budget and r["seed"] in spec.seeds),
                          key=lambda r: r["seed"])
            later = [t for r in mine for t in r["step_ms"][1:]]
            cal = calibrations.get(key)
            rows.append({
                "controller": name, "budget_ms": budget, "knob": CONTROLLERS[name].knob,
                "units": cal["units"] if cal else None,
                "calibrated_ms": cal["measured_s"] * 1e3 if cal else None,
                "budget_met": (not cal["below_floor"]) if cal else None,
                "episodes": len(mine), "seeds": [r["seed"] for r in mine],
                "median_step_ms": _quantile(later, 0.5), "p95_step_ms": _quantile(later, 0.95),
                "median_first_step_ms": _quantile([r["step_ms"][0] for r in mine], 0.5),
                **adapter.metrics(mine)})
    return {"problem": adapter.problem_name, "controllers": list(spec.controllers),
            "budgets_ms": list(spec.budgets_ms), "seeds": list(spec.seeds),
            "quality": adapter.quality_key, "rows": rows}


def _format(value, fmt: str) -> str:
    if value is None:
        return "-"
    if fmt == "ci":
        return value
    return format(value, fmt)


def table(adapter, summary: dict) -> str:
    """``compare.md``: one row per controller and budget."""
    head = ["controller", "budget ms", "knob", "episodes", "median ms/step", "p95 ms/step"]
    head += [title for title, _, _ in adapter.columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in summary["rows"]:
        cells = [row["controller"], f"{row['budget_ms']:g}",
                 f"{row['units']} {row['knob']}" if row["units"] is not None else "-",
                 str(row["episodes"]), _format(row["median_step_ms"], ".3g"),
                 _format(row["p95_step_ms"], ".3g")]
        for _, key, fmt in adapter.columns:
            value = row.get(key)
            if fmt == "ci" and value is not None:
                ci = row.get(key + "_ci95")
                value = f"{value:.2f} ({ci[0]:.2f}-{ci[1]:.2f})" if ci else f"{value:.2f}"
            cells.append(_format(value, fmt))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure(adapter, summary: dict, path: Path) -> None:
    """``compare.png``: quality against the median compute per step (log x), one line each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ppc_flight.util.io import write_figure_atomic

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for name in summary["controllers"]:
        rows = [r for r in summary["rows"] if r["controller"] == name
                and r["median_step_ms"] is not None and r.get(summary["quality"]) is not None]
        rows.sort(key=lambda r: r["median_step_ms"])
        if not rows:
            continue
        x = [r["median_step_ms"] for r in rows]
        y = [r[summary["quality"]] for r in rows]
        ci = [r.get(summary["quality"] + "_ci95") for r in rows]
        line, = ax.plot(x, y, "o-", label=name)
        if all(c is not None for c in ci):
            ax.errorbar(x, y, yerr=[[v - c[0] for v, c in zip(y, ci)], [c[1] - v for v, c in zip(y, ci)]],
                        fmt="none", ecolor=line.get_color(), alpha=0.5, capsize=3)
    ax.set_xscale("log")
    ax.set_xlabel("median compute per control step (ms, measured)")
    ax.set_ylabel(adapter.quality_label)
    ax.set_title(f"{summary['problem']}: quality vs compute ({len(summary['seeds'])} seeds)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    write_figure_atomic(fig, path, dpi=120)
    plt.close(fig)


def _check_out_dir(out: Path, fingerprint: dict) -> None:
    path = out / "compare_config.json"
    if path.exists():
        if read_json(path) != fingerprint:
            raise PPCInputError(f"--out {out} holds a comparison of a different problem or "
                                "configuration; choose another folder or remove it")
    else:
        write_json_atomic(path, fingerprint)


def _write(adapter, spec, calibrations, records, out: Path) -> dict:
    summary = summarise(adapter, spec, calibrations, records)
    write_json_atomic(out / "compare.json", summary)
    with atomic_file(out / "compare.md") as fh:
        fh.write(table(adapter, summary))
    return summary


def run_comparison(adapter, spec: ComparisonSpec, out: str | Path, *, workers: int = 1,
                   progress: bool = True) -> dict:
    """Run (or resume) the comparison ``spec`` into ``out``; returns ``compare.json``'s content."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _check_out_dir(out, spec.fingerprint)
    cal_file = out / "calibration.json"
    calibrations = read_json(cal_file) if cal_file.exists() else {}
    if not isinstance(calibrations, dict):
        raise PPCInputError(f"{cal_file} is corrupt; remove it")
    log = JsonLines(out / "runs.jsonl")
    records = log.read()
    done = {(r.get("controller"), r.get("budget_ms"), r.get("seed")) for r in records}
    cells = [(n, b) for n in spec.controllers for b in spec.budgets_ms]
    todo_cal = [(n, b) for n, b in cells if cell_key(n, b) not in calibrations]
    todo = [(n, b, s) for n, b in cells for s in spec.seeds if (n, b, s) not in done]
    label = f"compare[{adapter.problem_name}]"
    if todo_cal or todo:
        _run(adapter, spec, out, calibrations, records, log, todo_cal, todo, workers, progress,
             label)
    summary = _write(adapter, spec, calibrations, records, out)
    figure(adapter, summary, out / "compare.png")
    return summary


def _run(adapter, spec, out, calibrations, records, log, todo_cal, todo, workers, progress,
         label) -> None:
    """The calibrations still missing (one at a time), then the episodes still missing."""
    cal_file = out / "calibration.json"
    with ProcessPool(max(1, min(workers, max(len(todo), 1)))) as pool:
        for name, budget in todo_cal:                       # one at a time: timing alone
            if progress:
                print(f"{label}: calibrating {name} to {budget:g} ms per step ...",
                      file=sys.stderr, flush=True)
            pool.submit(calibrate_controller, adapter, name, budget)
            for cal in pool.results():
                calibrations[cal.pop("key")] = cal
                write_json_atomic(cal_file, calibrations)
        total = len(spec.controllers) * len(spec.budgets_ms) * len(spec.seeds)
        with Progress(total, label, enabled=progress, initial=total - len(todo)) as bar:
            for name, budget, seed in todo:
                units = Calibration.from_json(calibrations[cell_key(name, budget)]).units
                pool.submit(run_episode, adapter, name, budget, units, seed)
            for record in pool.results():
                log.append(record)
                records.append(record)
                _write(adapter, spec, calibrations, records, out)
                bar.update(1, f"{record['controller']}@{record['budget_ms']:g} seed "
                              f"{record['seed']}")
