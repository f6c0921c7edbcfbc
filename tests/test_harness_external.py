"""A problem from outside the package: a tiny one-file problem in its own distribution, built and
installed by pip into a folder on the path, registered through the ``ppc_flight.problems`` entry
point, runs through ``ppc-flight run`` and ``ppc-flight compare`` without any change to the
harness (in this process: the compiled SAME kernels are shared with the other tests)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ppc_flight.cli import main
from ppc_flight.errors import PPCInputError
from ppc_flight.harness import registry

PROBLEM = '''
"""A point mass on a line, pushed to x = 1: a problem written against the harness alone."""

import contextlib
from typing import NamedTuple

import numpy as np

from ppc_flight.core import (GaussianNoise, KernelHorizon, Setting, SimulatedModel,
                             SimulatedPlant, episode_streams, run_episode)
from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.episode import episode_status
from ppc_flight.harness.problem import CompareDefaults, Metric, Problem
from ppc_flight.util.jit import kernel


class Params(NamedTuple):
    dt_s: float


@kernel
def step(x, u, v, p, out):
    for b in range(x.shape[0]):
        out[b, 0] = x[b, 0] + p.dt_s * u[b, 0] + v[b, 0]


@kernel
def log_reward(x0, v, u, p, memo, out):
    for b in range(x0.shape[0]):
        x, total = x0[b, 0], 0.0
        for t in range(u.shape[0]):
            x = x + p.dt_s * u[t, 0] + v[b, t, 0]
            total -= 10.0 * (x - 1.0) ** 2
        out[b] = total


def load_config(name):
    return PlannerConfig(iterations_first=200, iterations_later=40)


def episode(cfg, build, seed, *, steps=None, scenario=None, log=None):
    noise = GaussianNoise((0.0,), (0.01,))
    model = SimulatedModel(step, Params(0.1), nu=1, start=(0.0,), prior_std=(0.01,),
                           disturbance=noise, obs_std=(0.01,))
    horizon = KernelHorizon(log_reward, Params(0.1), horizon=5, nx=1, u_low=(-2.0,),
                            u_high=(2.0,), disturbance=noise)
    setting = Setting(model, horizon, cfg, np.zeros((5, 1)), (1.0,))
    plant_rng, streams = episode_streams(seed)
    plant = SimulatedPlant(model, plant_rng)
    with contextlib.ExitStack() as stack:
        loop = run_episode(build(setting, stack), plant, steps or 10, streams, log=log,
                           fingerprint={"problem": "tiny", "seed": seed})
    final = float(plant.x[0])
    return {"seed": seed, "status": episode_status(loop),
            "step_ms": [d.wall_s * 1e3 for d in loop.decisions], "compile_s": loop.compile_s,
            "final_x": final, "arrived": abs(final - 1.0) < 0.2}


PROBLEM = Problem(name="tiny", summary="a point mass pushed to x = 1", load_config=load_config,
                  episode=episode, metrics=(Metric("arrived", "arrived", "rate"),
                                            Metric("final_x", "final x", "mean")),
                  plotted=("arrived",), resumable=True, calibration_steps=3,
                  compare=CompareDefaults(budgets_ms=(2.0,), seeds=2))
'''

PYPROJECT = '''
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "tiny-ppc-problem"
version = "0.1"

[project.entry-points."ppc_flight.problems"]
tiny = "tiny_ppc_problem:PROBLEM"
'''


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The tiny problem built (pip's isolated build, as ``tests/test_packaging.py`` builds the
    wheel) and installed into a folder of its own."""
    root = tmp_path_factory.mktemp("external")
    source = root / "src"
    (source / "tiny_ppc_problem").mkdir(parents=True)
    (source / "tiny_ppc_problem" / "__init__.py").write_text(textwrap.dedent(PROBLEM))
    (source / "pyproject.toml").write_text(textwrap.dedent(PYPROJECT))
    site = root / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(site), str(source)], check=True, capture_output=True)
    assert list(site.glob("tiny_ppc_problem-*.dist-info/entry_points.txt"))
    return site


@pytest.fixture
def installed(site, monkeypatch):
    """The installed problem's folder on the path (what ``PYTHONPATH`` or a venv gives)."""
    monkeypatch.syspath_prepend(str(site))
    registry.refresh()
    yield
    registry.refresh()


@pytest.mark.slow
def test_an_installed_problem_runs_through_run_and_compare(installed, tmp_path, capsys):
    assert "tiny" in registry.problem_names()
    out = tmp_path / "run"
    assert main(["run", "--problem", "tiny", "--seeds", "2", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["problem"] == "tiny" and summary["episodes"] == 2
    assert summary["arrived_rate"] == 1.0                 # PPC pushes the mass to x = 1
    assert not (out / "episodes").exists()                # step logs removed once recorded

    cmp = tmp_path / "cmp"
    assert main(["compare", "--problem", "tiny", "--controllers", "ppc,mppi", "--out", str(cmp),
                 "--quiet"]) == 0
    rows = json.loads((cmp / "compare.json").read_text())["rows"]
    assert [(r["controller"], r["episodes"]) for r in rows] == [("ppc", 2), ("mppi", 2)]
    assert "| ppc | defaults | 2 |" in (cmp / "compare.md").read_text()


def test_the_problem_is_unknown_without_its_package(tmp_path, capsys):
    registry.refresh()
    with pytest.raises(SystemExit) as e:
        main(["run", "--problem", "tiny", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "'tiny'" in err and "carhill" in err


def _dist_info(folder: Path, name: str, version: str, stem: str | None = None,
               **groups: dict[str, str]) -> None:
    """A hand-written ``NAME-VERSION.dist-info`` (or ``STEM.dist-info``) in ``folder``
    registering ``groups`` (group's last part -> {entry name: value}), what an installed
    distribution leaves on the path."""
    info = folder / f"{stem or f'{name}-{version}'}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    (info / "entry_points.txt").write_text("".join(
        f"[ppc_flight.{group}]\n" + "".join(f"{k} = {v}\n" for k, v in entries.items())
        for group, entries in groups.items()))


@pytest.fixture
def on_path(tmp_path, monkeypatch):
    """``on_path(folder, first=True)`` puts ``folder`` ahead of (or behind) the path, the
    registry read afresh before and after."""
    def put(folder: Path, first: bool = True) -> None:
        monkeypatch.setattr(sys, "path", [str(folder), *sys.path] if first
                            else [*sys.path, str(folder)])
        registry.refresh()
    yield put
    registry.refresh()


def test_a_name_registered_by_two_distributions_is_one_line_naming_both(tmp_path, on_path,
                                                                         capsys):
    _dist_info(tmp_path, "rival-problems", "2.0", problems={"carhill": "rival:PROBLEM"},
               controllers={"mppi": "rival:CONTROLLER"})
    on_path(tmp_path)
    assert "carhill" in registry.problem_names() and "mppi" in registry.controller_names()
    assert main(["run", "--problem", "carhill", "--out", str(tmp_path / "o")]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "ppc_flight.problems:carhill" in line and "more than one distribution" in line
    assert "rival-problems 2.0 ('rival:PROBLEM')" in line
    assert "ppc-flight" in line and "'ppc_flight.carhill.entry:PROBLEM'" in line
    with pytest.raises(PPCInputError, match=r"controllers:mppi .*rival-problems 2\.0 "
                                            r"\('rival:CONTROLLER'\)"):
        registry.controller("mppi")
    assert not (tmp_path / "o").exists()


def test_the_same_distribution_found_twice_is_no_clash(tmp_path, on_path):
    """Copies of one project whose names differ only as PEP 503 allows, of other versions (one
    in a folder named as old installers did, which importlib takes for another distribution):
    the first found on the path is read; a stale copy of ppc-flight behind it changes nothing."""
    ahead, behind, stale = tmp_path / "ahead", tmp_path / "behind", tmp_path / "stale"
    ahead.mkdir()
    (ahead / "twice_problem.py").write_text(
        "import dataclasses\nfrom ppc_flight.pendulum.problem import PROBLEM as PENDULUM\n"
        "PROBLEM = dataclasses.replace(PENDULUM, name='twice')\n")
    _dist_info(ahead, "twice_problem", "0.2", problems={"twice": "twice_problem:PROBLEM"})
    _dist_info(behind, "Twice.Problem", "0.1", "twice-problem-0.1", problems={"twice": "twice_problem:OLD"})
    _dist_info(stale, "PPC_Flight", "0.0.1", problems={"carhill": "ppc_flight.old:PROBLEM"})
    on_path(behind)
    on_path(ahead)
    on_path(stale, first=False)
    try:
        assert registry.problem_names().count("twice") == 1
        assert registry.problem("twice").name == "twice"
        assert registry.problem("carhill").name == "carhill"
    finally:
        sys.modules.pop("twice_problem", None)


def test_a_new_name_of_another_distribution_is_listed(tmp_path, on_path):
    _dist_info(tmp_path, "rocket-problems", "1.0", problems={"rocket": "rocket:PROBLEM"},
               controllers={"icem": "rocket:CONTROLLER"})
    on_path(tmp_path)
    assert {"carhill", "rocket"} <= set(registry.problem_names())
    assert "icem" in registry.controller_names()
    assert registry.problem("carhill").name == "carhill"
