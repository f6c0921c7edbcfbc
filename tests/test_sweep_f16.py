"""F-16 sweeps: routes and durations in the spec (validated before anything runs), one flight per
(point, route, seed, controller), and a tiny sweep whose records are the flights' own summaries."""

from __future__ import annotations

import json

import pytest

from ppc_flight.cli import main
from ppc_flight.errors import PPCInputError
from ppc_flight.sweep.runner import run_sweep
from ppc_flight.sweep.spec import load_spec, parse_spec
from sweep_cases import tiny_spec

SPEC = tiny_spec("""
problem = "f16"
seeds = 1
controllers = ["ppc"]
""", 60, 30, """
[base.flight]
duration_s = 0.64
[grid]
"planner.particles" = [10, 20]
[[routes]]
dem = "synthetic"
corridor_m = 1000.0
""")


def test_routes_and_durations_expand_and_are_validated(tmp_path):
    spec = parse_spec({"problem": "f16", "seeds": 2, "grid": {"flight.duration_s": [5.0, 10.0]},
                       "routes": [{"dem": "jacksboro"}, {"dem": "synthetic", "corridor_m": 900.0}]},
                      tmp_path)
    tasks = spec.tasks()
    assert len(tasks) == 2 * 2 * 2 and len({t.id for t in tasks}) == 8
    assert {t.scenario.dem for t in tasks} == {"jacksboro", "synthetic"}
    assert {t.cfg.flight.duration_s for t in tasks} == {5.0, 10.0}
    # a DEM path is relative to the spec's folder
    spec = parse_spec({"problem": "f16", "routes": [{"dem": "dems/x.tif"}]}, tmp_path)
    assert spec.scenarios[0].dem == str(tmp_path / "dems/x.tif")
    with pytest.raises(PPCInputError, match="routes\\[0\\].corridor_m"):
        parse_spec({"problem": "f16", "routes": [{"corridor_m": -5.0}]}, tmp_path)
    with pytest.raises(PPCInputError, match="routes\\[0\\].*wind"):
        parse_spec({"problem": "f16", "routes": [{"wind": 3}]}, tmp_path)
    with pytest.raises(PPCInputError, match="routes: not a key of problem = 'carhill'"):
        parse_spec({"problem": "carhill", "routes": [{"dem": "jacksboro"}]}, tmp_path)
    with pytest.raises(Exception, match="flight.duration_s"):
        parse_spec({"problem": "f16", "grid": {"flight.duration_s": [-1.0]}}, tmp_path).tasks()


@pytest.mark.slow
def test_a_tiny_f16_sweep_records_the_flights(tmp_path, capsys):
    (tmp_path / "spec.toml").write_text(SPEC)
    spec = load_spec(tmp_path / "spec.toml")
    result = run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    assert result["ran"] == 2 and result["failed"] == 0
    records = [json.loads(p.read_text()) for p in sorted((tmp_path / "out" / "tasks").glob("*.json"))]
    assert all(r["status"] == "ok" and r["scenario"]["dem"] == "synthetic" for r in records)
    assert all(r["duration_s"] > 0.3 and r["min_agl_m"] > 0 for r in records)
    assert main(["sweep", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "out"),
                 "--workers", "1", "--quiet"]) == 0          # resumes: nothing left to run
    summary = (tmp_path / "out" / "summary.csv").read_text()
    assert summary.splitlines()[0].startswith("scenario,planner.particles,controller")
    assert "ok_rate" in summary and (tmp_path / "out" / "sweep.png").stat().st_size > 0
