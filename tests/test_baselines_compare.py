"""The baselines' controller obeys the Controller protocol and is deterministic for a seed; the
registry builds every controller; ``ppc-flight compare`` on car-hill writes its three files and a
re-run recomputes nothing; bad options are one line, exit 2."""

from __future__ import annotations

import contextlib
import json

import numpy as np
import pytest
from test_carhill_cli import TINY
from test_cli_bad_input import assert_one_line_error, run_cli

from ppc_flight.baselines import registry
from ppc_flight.baselines.planner import PlannerController
from ppc_flight.carhill.compare import CarHillComparison, setting
from ppc_flight.carhill.config import load_config
from ppc_flight.cli import main
from ppc_flight.core.controller import Controller
from ppc_flight.util.io import JsonLines


@pytest.fixture
def tiny_cfg(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return load_config(str(path)), path


@pytest.mark.parametrize("name", ["mppi", "cem"])
def test_planner_controller_obeys_the_protocol_and_repeats_for_a_seed(tiny_cfg, name):
    cfg, _ = tiny_cfg
    with contextlib.ExitStack() as stack:
        controller = registry.build_controller(name, setting(cfg), 16, stack)
    assert isinstance(controller, PlannerController) and isinstance(controller, Controller)
    episode = CarHillComparison(cfg).episode
    a, b = episode(name, 16, 3), episode(name, 16, 3)
    assert a["controls"] == b["controls"] and a["states"] == b["states"]
    assert len(a["controls"]) == cfg.experiment.steps
    assert all(abs(u) <= cfg.model.u_max for u in a["controls"])
    assert episode(name, 16, 4)["controls"] != a["controls"]


def test_every_controller_meets_the_same_plant(tiny_cfg):
    """Same seed, any controller: the first observation (the plant's first draw) is the same."""
    cfg, _ = tiny_cfg
    first = {n: CarHillComparison(cfg).episode(n, 8, 0, 1)["states"][0] for n in ("ppc", "mppi")}
    assert first["ppc"] == first["mppi"]


def test_ppc_knob_scales_iterations_and_schedules(tiny_cfg):
    cfg, _ = tiny_cfg
    scaled = registry.ppc_config(cfg.planner, 30)
    assert scaled.iterations_later == 30 and scaled.iterations_first == 30 * registry.FIRST_FACTOR
    assert scaled.rho_later()[-1] == cfg.planner.rho_later()[-1]


def test_compare_writes_its_files_and_resumes(tiny_cfg, tmp_path, capsys):
    _, toml = tiny_cfg
    out = tmp_path / "cmp"
    argv = ["compare", "--config", str(toml), "--seeds", "2", "--budget-ms", "1", "3",
            "--controllers", "ppc,mppi,cem", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    summary = json.loads((out / "compare.json").read_text())
    assert len(summary["rows"]) == 6
    for row in summary["rows"]:
        assert row["episodes"] == 2 and row["seeds"] == [0, 1]
        for key in ("success_rate", "success_rate_ci95", "median_time_to_goal_s", "mean_cost",
                    "median_step_ms", "p95_step_ms", "mean_violations", "units"):
            assert key in row
    assert "| ppc | 3 |" in (out / "compare.md").read_text()
    assert (out / "compare.png").stat().st_size > 5000
    cal = json.loads((out / "calibration.json").read_text())
    assert set(cal) == {f"{n}@{b}" for n in ("ppc", "mppi", "cem") for b in (1, 3)}
    for c in cal.values():       # what the calibration measured fits the budget (or is flagged)
        assert c["measured_s"] <= 1.15 * c["budget_s"] or c["below_floor"]
    records = JsonLines(out / "runs.jsonl").read()
    assert len(records) == 12
    mtimes = (out / "runs.jsonl").stat().st_mtime_ns, (out / "calibration.json").stat().st_mtime_ns

    assert main(argv) == 0          # nothing left to do: nothing recomputed
    assert JsonLines(out / "runs.jsonl").read() == records
    assert ((out / "runs.jsonl").stat().st_mtime_ns,
            (out / "calibration.json").stat().st_mtime_ns) == mtimes

    # a torn last line (killed mid-write) is dropped and that episode alone is run again
    lines = (out / "runs.jsonl").read_text().splitlines(keepends=True)
    (out / "runs.jsonl").write_text("".join(lines[:-1]) + lines[-1][:40])
    assert main(argv) == 0
    again = JsonLines(out / "runs.jsonl").read()
    assert len(again) == 12 and again[:11] == records[:11]


def test_compare_refuses_another_configuration_in_the_same_folder(tiny_cfg, tmp_path):
    _, toml = tiny_cfg
    out = tmp_path / "cmp"
    assert main(["compare", "--config", str(toml), "--seeds", "1", "--budget-ms", "1",
                 "--controllers", "mppi", "--out", str(out), "--quiet"]) == 0
    assert main(["compare", "--config", "hard", "--seeds", "1", "--budget-ms", "1",
                 "--controllers", "mppi", "--out", str(out), "--quiet"]) == 2


@pytest.mark.parametrize("argv, needles", [
    (["compare", "--controllers", "ppc,foo"], ["--controllers = 'ppc,foo'", "ppc,mppi,cem,nmpc"]),
    (["compare", "--controllers", "ppc,ppc"], ["--controllers = 'ppc,ppc'", "distinct"]),
    (["compare", "--budget-ms", "0"], ["--budget-ms = 0", "allowed (0, 600000]"]),
    (["compare", "--budget-ms", "nan"], ["--budget-ms = 'nan'", "finite"]),
    (["compare", "--budget-ms", "5", "5"], ["--budget-ms 5 5", "repeated"]),
    (["compare", "--seeds", "0"], ["--seeds = 0", "allowed [1, 100000]"]),
    (["compare", "--workers", "0"], ["--workers = 0", "allowed [1, 64]"]),
    (["compare", "--problem", "moon"], ["--problem", "moon"]),
    (["compare", "--duration-s", "-1"], ["--duration-s = -1", "allowed (0, 3600]"]),
    (["compare", "--problem", "f16", "--controllers", "nmpc"], ["nmpc", "car-hill only"]),
    (["compare", "--problem", "f16", "--steps", "3"], ["--steps", "--problem carhill"]),
])
def test_bad_options_are_one_line(argv, needles, tmp_path):
    assert_one_line_error(run_cli(*argv, "--out", str(tmp_path / "o")), *needles)


def test_missing_nmpc_is_one_line(monkeypatch):
    """Without the NMPC module (None in sys.modules: its import fails), asking for it is a
    one-line input error naming the option."""
    import sys
    monkeypatch.setitem(sys.modules, "ppc_flight.baselines.nmpc", None)
    with pytest.raises(registry.PPCInputError, match="--controllers nmpc: the NMPC baseline"):
        registry.check_available(["ppc", "nmpc"], "carhill")
