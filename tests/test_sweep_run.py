"""A sweep on a LocalCluster: the same records with 1 and 2 workers (timings and worker aside),
a re-run recomputes nothing (record files untouched), and deleted records are recomputed alone."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ppc_flight.cli import main
from ppc_flight.sweep.runner import TIMING_KEYS, run_sweep
from ppc_flight.sweep.spec import load_spec
from sweep_cases import tiny_spec

#: long end-to-end runs: the slow tier (python -m pytest -m slow)
pytestmark = pytest.mark.slow

SPEC = tiny_spec("""
problem = "carhill"
config = "hard"
seeds = 2
controllers = ["ppc"]
""", 300, 40, """
[base.experiment]
steps = 3
[grid]
"planner.later_schedule.every" = [10, 20]
""")


def outcome(folder: Path) -> dict:
    records = {}
    for path in sorted((folder / "tasks").glob("*.json")):
        r = json.loads(path.read_text())
        records[path.stem] = {k: v for k, v in r.items() if k not in TIMING_KEYS}
    return records


def stamps(folder: Path) -> dict:
    return {p.name: p.stat().st_mtime_ns for p in (folder / "tasks").glob("*.json")}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    (tmp / "spec.toml").write_text(SPEC)
    spec = load_spec(tmp / "spec.toml")
    one = run_sweep(spec, tmp / "one", workers=1, progress=False)
    assert main(["sweep", str(tmp / "spec.toml"), "--out", str(tmp / "two"), "--workers", "2",
                 "--quiet"]) == 0
    return spec, tmp, one


def test_one_and_two_workers_give_the_same_records(runs):
    spec, tmp, one = runs
    assert one == {**one, "total": 4, "ran": 4, "skipped": 0, "failed": 0}
    a, b = outcome(tmp / "one"), outcome(tmp / "two")
    assert sorted(a) == sorted(t.id for t in spec.tasks()) and a == b
    assert all(len(r["states"]) == 4 for r in a.values())
    assert sorted(r["point"]["planner.later_schedule.every"] for r in a.values()) == [10, 10, 20, 20]
    workers = {json.loads(p.read_text())["worker"] for p in (tmp / "two" / "tasks").glob("*.json")}
    assert workers and workers <= {"0", "1"}


def test_results_tables_and_figure(runs):
    _, tmp, _ = runs
    rows = (tmp / "two" / "results.csv").read_text().splitlines()
    assert len(rows) == 5 and "planner.later_schedule.every" in rows[0] and "worker" in rows[0]
    summary = (tmp / "two" / "summary.csv").read_text().splitlines()
    assert len(summary) == 3 and "success_rate_lo" in summary[0] and "cost_hi" in summary[0]
    assert (tmp / "two" / "sweep.png").stat().st_size > 10_000


def test_rerun_recomputes_nothing_and_deleted_records_alone(runs):
    spec, tmp, _ = runs
    folder = tmp / "one"
    before, records = stamps(folder), outcome(folder)
    again = run_sweep(spec, folder, workers=1, progress=False)
    assert (again["ran"], again["skipped"]) == (0, 4) and stamps(folder) == before
    gone = sorted(before)[:2]
    for name in gone:
        (folder / "tasks" / name).unlink()
    third = run_sweep(spec, folder, workers=2, progress=False)
    assert (third["ran"], third["skipped"]) == (2, 2)
    after = stamps(folder)
    assert {n: t for n, t in after.items() if n not in gone} == {
        n: t for n, t in before.items() if n not in gone}
    assert all(after[n] != before[n] for n in gone) and outcome(folder) == records


def test_a_killed_client_resumes_without_recomputing_finished_tasks(runs):
    """SIGKILL the sweep's client once some records exist; the re-run keeps every record it finds
    (files untouched) and completes the rest, with the uninterrupted run's outcome."""
    import os
    import signal
    import subprocess
    import sys
    import time

    spec, tmp, _ = runs
    out = tmp / "killed"
    text = SPEC.replace("seeds = 2", "seeds = 6")
    (tmp / "spec6.toml").write_text(text)
    proc = subprocess.Popen([sys.executable, "-m", "ppc_flight.cli", "sweep", str(tmp / "spec6.toml"),
                             "--out", str(out), "--workers", "1", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "tasks").is_dir() and len(list((out / "tasks").glob("*.json"))) >= 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = stamps(out)
    assert 2 <= len(before) < 12
    assert main(["sweep", str(tmp / "spec6.toml"), "--out", str(out), "--workers", "1",
                 "--quiet"]) == 0
    after = stamps(out)
    assert len(after) == 12
    assert {k: after[k] for k in before} == before          # finished tasks not recomputed
    uninterrupted = tmp / "whole"
    assert main(["sweep", str(tmp / "spec6.toml"), "--out", str(uninterrupted), "--workers", "2",
                 "--quiet"]) == 0
    assert outcome(out) == outcome(uninterrupted)


def test_helper_threads_get_only_the_cores_the_workers_leave_free(runs):
    """A compute-only setting: it never changes a task's id, and the local cluster caps it."""
    from dataclasses import replace

    from ppc_flight.sweep.runner import share_cores
    from ppc_flight.sweep.spec import task_id

    spec = runs[0]
    task = spec.tasks()[0]
    more = replace(task.cfg, planner=replace(task.cfg.planner, helper_threads=3))
    assert task_id("carhill", more, task.seed, task.controller, task.knob) == task.id
    task = replace(task, cfg=more)
    assert share_cores(task, 2, 1, cores=2).cfg.planner.helper_threads == 0
    assert share_cores(task, 1, 1, cores=4).cfg.planner.helper_threads == 3
    assert share_cores(task, 2, 1, cores=6).cfg.planner.helper_threads == 2
