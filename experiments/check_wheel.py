"""A wheel works from any folder: build it, install it into a fresh virtual environment, run the
commands from an unrelated folder, and compare their results with the same commands run by this
interpreter (the development install) -- they must be identical, timings aside.

    python experiments/check_wheel.py [--keep DIR]

Runs ``carhill --config paper`` and ``--config hard`` (1 seed, 5 steps), ``fly --duration-s 5``,
``terrain-ref`` and ``experiments/model_mismatch.py``.  Needs the package index (or a pip cache)
for the wheel's dependencies; about 5 minutes on 2 cores.  Writes ``check_wheel.json`` into the
work folder and prints one line per check; exit code 1 if any differs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TIMINGS = {"compute_s", "total_s", "wall_s", "first_horizon_s", "median_step_ms", "episode_s",
           "det_first_horizon_s", "realtime_factor", "realtime_factor_later", "compile_s",
           "compute_first_horizon_s", "compute_per_later_horizon_s", "dem"}
CHECKS = {
    "carhill_paper": (["carhill", "--config", "paper", "--seeds", "1", "--steps", "5", "--quiet"],
                      "summary.json"),
    "carhill_hard": (["carhill", "--config", "hard", "--seeds", "1", "--steps", "5", "--quiet"],
                     "summary.json"),
    "carhill_paper_open": (["carhill", "--config", "paper-open", "--seeds", "1", "--steps", "5",
                            "--quiet"], "summary.json"),
    "fly": (["fly", "--duration-s", "5", "--quiet"], "summary.json"),
    "terrain_ref": (["terrain-ref"], "summary.json"),
}


def _strip(d):
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if k not in TIMINGS}
    if isinstance(d, list):
        return [_strip(v) for v in d]
    return d


def _env(who: str) -> dict:
    """The wheel's runs see no PYTHONPATH: they import the installed package only."""
    env = dict(os.environ)
    if who == "wheel":
        env.pop("PYTHONPATH", None)
    return env


def _run(who: str, python: Path, args: list[str], cwd: Path) -> None:
    subprocess.run([str(python), *args], cwd=cwd, check=True, stdout=subprocess.DEVNULL,
                   env=_env(who))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", type=Path, default=None, help="work folder to keep (default: a temporary one)")
    args = ap.parse_args(argv)
    work = args.keep or Path(tempfile.mkdtemp(prefix="ppc-wheel-"))
    work.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(work / "dist"),
                    str(ROOT)], check=True)
    (whl,) = (work / "dist").glob("ppc_flight-*.whl")
    venv.create(work / "venv", with_pip=True)
    python = work / "venv" / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "-q", str(whl)], check=True)
    elsewhere = work / "elsewhere"          # an unrelated folder: no repository around it
    elsewhere.mkdir(exist_ok=True)
    results, ok = {}, True
    for name, (cmd, summary) in CHECKS.items():
        outs = {}
        for who, py, cwd in (("wheel", python, elsewhere), ("development", Path(sys.executable), ROOT)):
            out = work / who / name
            _run(who, py, ["-m", "ppc_flight.cli", *cmd, "--out", str(out)], cwd)
            outs[who] = _strip(json.loads((out / summary).read_text()))
        same = outs["wheel"] == outs["development"]
        ok &= same
        results[name] = same
        print(f"{'same' if same else 'DIFFERENT'}: ppc-flight {' '.join(cmd)}")
    mismatch = {}
    for who, py, cwd in (("wheel", python, elsewhere), ("development", Path(sys.executable), ROOT)):
        out = work / who / "mismatch"
        _run(who, py, [str(ROOT / "experiments" / "model_mismatch.py"), "--out", str(out)], cwd)
        mismatch[who] = json.loads((out / "mismatch.json").read_text())
    same = _strip(mismatch["wheel"]) == _strip(mismatch["development"])
    ok &= same
    results["model_mismatch"] = same
    print(f"{'same' if same else 'DIFFERENT'}: experiments/model_mismatch.py")
    (work / "check_wheel.json").write_text(json.dumps({"wheel": whl.name, "same": results}, indent=2))
    print(f"work folder {work}; {'all identical' if ok else 'SOME DIFFER'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
