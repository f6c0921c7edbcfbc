"""A sweep's tables and figure from its records: ``results.csv`` (one row per task),
``summary.csv`` (over seeds, per grid point and controller: mean and 95 % interval) and
``sweep.png`` (each metric against each swept parameter).

Intervals: Wilson's for the rates (car-hill: success, reached; F-16: flights with status ok);
Student's t for the means (car-hill: cost, time to goal over the episodes that reached it; F-16:
the deviations, min AGL and max load factor; both: compute per step); None below two values.
F-16 rows and summaries carry the route flown (``route``).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from ppc_flight.carhill.experiment import wilson_interval
from ppc_flight.sweep.runner import median_later_step_ms, task_path
from ppc_flight.sweep.spec import SweepSpec
from ppc_flight.util.io import atomic_file, read_json, write_figure_atomic

def _carhill_metrics(r: dict) -> dict:
    return {"success": bool(r["success"]), "reached": r["time_to_goal_s"] is not None,
            "time_to_goal_s": r["time_to_goal_s"], "cost": r["cost"],
            "violations": r["violations"], "trapped_in_valley": r["trapped_in_valley"]}


_F16_METRICS = ("max_horizontal_dev_m", "max_vertical_dev_m", "rms_horizontal_dev_m",
                "rms_vertical_dev_m", "min_agl_m", "max_load_factor")


def _f16_metrics(r: dict) -> dict:
    return {"ok": r["status"] == "ok", "status": r["status"],
            **{k: r[k] for k in _F16_METRICS}}


class ProblemTable(NamedTuple):
    """What a problem's records give: ``metrics(record)`` the row's metric columns, the ``rates``
    and ``means`` summarised over seeds, and the ``plotted`` summary columns with axis labels."""

    metrics: Callable[[dict], dict]
    rates: tuple[str, ...]
    means: tuple[str, ...]
    plotted: tuple[tuple[str, str], ...]


TABLES = {
    "carhill": ProblemTable(_carhill_metrics, ("success", "reached"),
                            ("time_to_goal_s", "cost", "step_ms"),
                            (("success_rate", "success rate"), ("cost_mean", "closed-loop cost"),
                             ("step_ms_mean", "compute per step, ms"))),
    "f16": ProblemTable(_f16_metrics, ("ok",), _F16_METRICS + ("step_ms",),
                        (("ok_rate", "ok rate"),
                         ("rms_vertical_dev_m_mean", "rms vertical deviation, m"),
                         ("max_horizontal_dev_m_mean", "max horizontal deviation, m"),
                         ("step_ms_mean", "compute per step, ms"))),
}


def route_label(route: dict | None) -> str:
    """A route's short label for tables: its DEM file name and end points."""
    if not route:
        return ""
    dem = Path(str(route["dem"])).name
    ends = (f" {tuple(route['start_latlon'])}->{tuple(route['end_latlon'])}"
            if route.get("start_latlon") else "")
    return dem + ends


def rows(spec: SweepSpec, out: Path) -> list[dict]:
    """One flat row per task with a record, in the spec's task order."""
    metrics = TABLES[spec.problem].metrics
    table = []
    for task in spec.tasks():
        path = task_path(out, task)
        if not path.exists():
            continue
        r = read_json(path)
        row = {"task_id": task.id, "controller": task.controller,
               "knob": "" if task.knob is None else task.knob, "seed": task.seed}
        if spec.problem == "f16":
            row["route"] = route_label(r.get("route"))
        point = dict(task.point)
        row.update({p: point.get(p, "") for p in spec.paths})
        row.update(metrics(r))
        row.update({"step_ms": median_later_step_ms(r), "first_step_ms": r["step_ms"][0],
                    "compile_s": r["compile_s"], "wall_s": r["wall_s"], "worker": r["worker"]})
        table.append(row)
    return table


def t_interval(values: list[float]) -> tuple[float | None, float | None, float | None]:
    """(mean, lower, upper) of the 95 % Student-t interval of the mean."""
    from scipy import stats

    if not values:
        return None, None, None
    mean = float(np.mean(values))
    if len(values) < 2:
        return mean, None, None
    half = stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / math.sqrt(len(values))
    return mean, mean - float(half), mean + float(half)


def summarize(spec: SweepSpec, table: list[dict]) -> list[dict]:
    table_of = TABLES[spec.problem]
    rates, means = table_of.rates, table_of.means
    keys = ("route",) * (spec.problem == "f16") + spec.paths
    groups: dict[tuple, list[dict]] = {}
    for row in table:
        groups.setdefault(tuple(row[p] for p in keys) + (row["controller"],), []).append(row)
    out = []
    for key, members in groups.items():
        s = dict(zip(keys, key[:-1]))
        s.update({"controller": key[-1], "knob": members[0]["knob"], "seeds": len(members)})
        for name in rates:
            wins = sum(bool(r[name]) for r in members)
            lo, hi = wilson_interval(wins, len(members))
            s.update({f"{name}_rate": wins / len(members), f"{name}_rate_lo": lo,
                      f"{name}_rate_hi": hi})
        for name in means:
            mean, lo, hi = t_interval([r[name] for r in members if r[name] is not None])
            s.update({f"{name}_mean": mean, f"{name}_lo": lo, f"{name}_hi": hi})
        out.append(s)
    return out


def write_csv(path: Path, table: list[dict]) -> None:
    with atomic_file(path) as fh:
        if not table:
            return
        w = csv.DictWriter(fh, fieldnames=list(table[0]), lineterminator="\n")
        w.writeheader()
        w.writerows({k: "" if v is None else v for k, v in row.items()} for row in table)


def plot(spec: SweepSpec, summary: list[dict], path: Path) -> None:
    """Each metric (rows) against each swept parameter (columns); one line per controller and
    value of the other parameters, with the 95 % intervals."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = TABLES[spec.problem].plotted
    paths = spec.paths or ("controller",)
    fig, axes = plt.subplots(len(metrics), len(paths), squeeze=False,
                             figsize=(4.2 * len(paths), 2.8 * len(metrics)))
    for j, p in enumerate(paths):
        values = list(dict.fromkeys(s[p] for s in summary))
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        xs = {v: (v if numeric else i) for i, v in enumerate(values)}
        lines: dict[str, list[dict]] = {}
        for s in summary:
            other = ", ".join(f"{q}={s[q]}" for q in spec.paths if q != p and s[q] != "")
            if len(spec.routes) > 1:
                other = ", ".join(filter(None, (s["route"], other)))
            label = s["controller"] + (f" ({other})" if other else "")
            lines.setdefault(label, []).append(s)
        for i, (key, title) in enumerate(metrics):
            ax = axes[i][j]
            stem = key[:-len("_mean")] if key.endswith("_mean") else key
            lo_key, hi_key = stem + "_lo", stem + "_hi"
            for label, members in lines.items():
                members = sorted(members, key=lambda s: xs[s[p]])
                x = [xs[s[p]] for s in members]
                y = np.array([np.nan if s[key] is None else s[key] for s in members], float)
                lo = np.array([np.nan if s[lo_key] is None else s[lo_key] for s in members], float)
                hi = np.array([np.nan if s[hi_key] is None else s[hi_key] for s in members], float)
                ax.errorbar(x, y, yerr=[np.nan_to_num(y - lo), np.nan_to_num(hi - y)],
                            marker="o", capsize=3, label=label)
            if not numeric:
                ax.set_xticks(list(xs.values()), [str(v) for v in values])
            ax.set_xlabel(p)
            ax.set_ylabel(title)
            ax.grid(alpha=0.3)
        axes[0][j].legend(fontsize=7)
    fig.tight_layout()
    write_figure_atomic(fig, path, dpi=110)
    plt.close(fig)


def write_results(spec: SweepSpec, out: Path) -> list[dict]:
    """``results.csv``, ``summary.csv`` and ``sweep.png`` in ``out``; returns the summary."""
    table = rows(spec, out)
    summary = summarize(spec, table)
    write_csv(out / "results.csv", table)
    write_csv(out / "summary.csv", summary)
    if summary:
        plot(spec, summary, out / "sweep.png")
    return summary
