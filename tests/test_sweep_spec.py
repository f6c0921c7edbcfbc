"""The sweep spec: expansion into tasks with stable ids, and every bad path, value or option a
one-line error (exit 2) before any work."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_cli_bad_input import assert_one_line_error, run_cli

from ppc_flight.errors import PPCInputError
from ppc_flight.sweep.spec import parse_spec

BASE = {"experiment": {"steps": 3}, "planner": {"iterations_first": 400, "iterations_later": 60}}


def spec(**kw):
    return parse_spec({"config": "hard", "base": BASE, **kw}, Path("."))


def test_expansion_is_the_product_plus_points_with_stable_distinct_ids():
    grid = {"planner.later_schedule.every": [10, 20], "model.u_max": [3.0, 4.0]}
    s = spec(grid=grid, seeds=2, controllers=["ppc", "mppi"], knob={"mppi": 100},
             points=[{"planner.particles": 10}, {"model.u_max": 3.0,
                                                  "planner.later_schedule.every": 10}])
    tasks = s.tasks()
    assert len(tasks) == (4 + 1) * 2 * 2          # the repeated product point runs once
    assert len({t.id for t in tasks}) == len(tasks)
    assert [t.id for t in tasks] == [t.id for t in spec(
        grid=grid, seeds=2, controllers=["ppc", "mppi"], knob={"mppi": 100},
        points=[{"planner.particles": 10}]).tasks()]   # ids depend on the task, not the spec
    assert s.paths == ("planner.later_schedule.every", "model.u_max", "planner.particles")
    first = tasks[0]
    assert first.cfg.planner.later_schedule.every == 10 and first.cfg.model.u_max == 3.0
    assert first.cfg.experiment.steps == 3 and first.cfg.name == "hard"
    assert tasks[-1].cfg.planner.particles == 10 and tasks[-1].knob == 100


def test_id_changes_with_seed_config_controller_and_knob():
    base = spec(seeds=[0]).tasks()[0].id
    assert spec(seeds=[1]).tasks()[0].id != base
    assert spec(seeds=[0], grid={"model.u_max": [3.5]}).tasks()[0].id != base
    assert spec(seeds=[0], knob=60).tasks()[0].id != base
    assert spec(seeds=[0], controllers=["mppi"], knob=60).tasks()[0].id != base


@pytest.mark.parametrize("kw, needle", [
    ({"grid": {"planner.nope": [1]}}, "unknown parameter path 'planner.nope'"),
    ({"grid": {"model.u_max.x": [1]}}, "'model.u_max' is not a table"),
    ({"grid": {"model.u_max": [4.0, -1.0]}}, "model.u_max = -1.0 is out of range"),
    ({"grid": {"model.friction": ["ice"]}}, "model.friction = 'ice' is not allowed"),
    ({"grid": {"model.u_max": []}}, "non-empty list"),
    ({"controllers": ["mppi"]}, "needs a fixed knob"),
    ({"controllers": ["lqr"]}, "'lqr'"),
    ({"knob": {"ppc": 0}}, "knob.ppc = 0 is out of range"),
    ({"seeds": 0}, "seeds = 0 is out of range"),
    ({"problem": "f16"}, "config = 'hard' (problem 'f16': 'paper' or a TOML file)"),
    ({"problem": "f16", "config": "paper", "base": {}, "routes": 3}, "routes must be an array"),
    ({"problem": "wing"}, "problem = 'wing' is not allowed"),
    ({"grids": {}}, "unknown spec key grids"),
])
def test_bad_spec_is_one_input_error(kw, needle):
    with pytest.raises(PPCInputError, match=None) as e:
        spec(**kw).tasks()
    assert needle in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("text, extra, needles", [
    ('[grid]\n"planner.nope" = [1, 2]\n', [], ["unknown parameter path 'planner.nope'"]),
    ('[grid]\n"planner.particles" = [10, 0]\n', [], ["planner.particles = 0", "out of range"]),
    ('problem = "f16"\n[[routes]]\ncorridor_m = -1.0\n', [], ["routes[0].corridor_m = -1.0"]),
    ('seeds = 2\n', ["--scheduler", "udp://x"], ["--scheduler = 'udp://x'"]),
    ('seeds = 2\n', ["--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"],
     ["--workers is for --scheduler local"]),
    ('seeds = 2\n', ["--workers", "0"], ["--workers = 0 is out of range"]),
    ('seeds = [\n', [], ["not valid TOML"]),
])
def test_cli_bad_spec_or_option_exits_2_one_line(tmp_path, text, extra, needles):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    proc = run_cli("sweep", str(path), "--out", str(tmp_path / "out"), *extra)
    assert_one_line_error(proc, *needles)
    assert not (tmp_path / "out" / "tasks").exists()


@pytest.mark.parametrize("name", sorted(p.name for p in (
    Path(__file__).resolve().parents[1] / "experiments" / "sweeps").glob("*.toml")))
def test_every_shipped_spec_expands(name):
    from ppc_flight.sweep.spec import load_spec

    spec = load_spec(Path(__file__).resolve().parents[1] / "experiments" / "sweeps" / name)
    tasks = spec.tasks()
    assert tasks and len({t.id for t in tasks}) == len(tasks)
    if name == "f16_robustness.toml":        # 5 weather points x 2 routes x 10 seeds
        assert len(tasks) == 100
        weather = {(t.cfg.disturbance.turbulence, t.cfg.disturbance.wind_kts,
                    t.cfg.wind_estimate.estimate, t.cfg.wind_estimate.walk_sd_fps) for t in tasks}
        assert weather == {("none", 0.0, False, 0.3), ("moderate", 0.0, True, 5.0),
                           ("severe", 0.0, True, 5.0), ("none", 30.0, False, 0.3),
                           ("none", 30.0, True, 0.3)}


def test_chosen_points_share_one_axis_and_a_product_gets_one_per_parameter():
    from ppc_flight.sweep.results import point_label, sparse_points

    chosen = parse_spec({"problem": "carhill", "points": [
        {"planner.particles": 10}, {"planner.horizon": 10}]}, Path("."))
    assert sparse_points(chosen)
    assert [point_label({p: point.get(p, "") for p in chosen.paths}, chosen.paths)
            for point in chosen.points] == ["base", "particles=10", "horizon=10"]
    product = parse_spec({"problem": "carhill", "grid": {"planner.particles": [10, 20],
                                                         "planner.horizon": [10, 20]}},
                         Path("."))
    assert not sparse_points(product)
