"""The kernels' disk cache is keyed by the whole package's source, so that an edit of a kernel in
one module recompiles the kernels of other modules that inline it (numba alone would not), and a
user's kernel by the user's sources it reaches as well; the block kernels specialised to a
problem's kernels are cached too and plan as the generic ones."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import numpy as np
import pytest

from ppc_flight.core import same_kernels, specialised
from ppc_flight.core.model import no_anticipation
from ppc_flight.core.specialised import specialised_block
from ppc_flight.util import jit
from ppc_flight.util.jit import kernel


def _tree(root: Path, rollout: str) -> Path:
    (root / "sub").mkdir(parents=True, exist_ok=True)
    (root / "reward.py").write_text("from .sub.rollout import step\n")
    (root / "sub" / "rollout.py").write_text(rollout)
    (root / "notes.txt").write_text("not source")
    return root


def test_the_digest_changes_with_any_source_file_and_only_with_source(tmp_path):
    a = _tree(tmp_path / "a", "def step(x):\n    return x + 1\n")
    b = _tree(tmp_path / "b", "def step(x):\n    return x + 1\n")
    assert jit.source_digest(a) == jit.source_digest(b)
    (b / "notes.txt").write_text("other text")
    assert jit.source_digest(a) == jit.source_digest(b)
    (b / "sub" / "rollout.py").write_text("def step(x):\n    return x + 2\n")
    assert jit.source_digest(a) != jit.source_digest(b)


def test_the_cache_folder_is_the_packages_under_numba_cache_dir(tmp_path, monkeypatch):
    assert numba.config.CACHE_DIR == str(jit.cache_folder())
    assert Path(numba.config.CACHE_DIR).name == jit.source_digest()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert jit.cache_folder() == tmp_path / jit.source_digest()
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jit.cache_folder() == tmp_path / "xdg" / "ppc-flight" / "numba" / jit.source_digest()


USER_A = """
from ppc_flight.util.jit import kernel


@kernel(inline="always")
def f():
    return {value}
"""

USER_B = """
from ppc_flight.util.jit import kernel

from .a import f


@kernel
def g():
    return f() + 0.0
"""


def test_a_users_kernel_recompiles_when_a_module_it_inlines_changes(tmp_path):
    """numba stamps ``b.g``'s cache with ``b.py`` alone: after an edit of ``a.py`` it would load
    ``g`` returning the old ``f``.  Unchanged, the second process loads ``g`` from the cache."""
    (tmp_path / "userpkg").mkdir()
    (tmp_path / "userpkg" / "__init__.py").write_text("")
    (tmp_path / "userpkg" / "b.py").write_text(textwrap.dedent(USER_B))
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONDONTWRITEBYTECODE": "1"}
    script = ("import json\nfrom userpkg.b import g\nvalue = g()\n"
              "print(json.dumps([value, sum(g.stats.cache_hits.values())]))")

    def run(value: str) -> list:
        (tmp_path / "userpkg" / "a.py").write_text(textwrap.dedent(USER_A.format(value=value)))
        done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                              text=True, check=True)
        return json.loads(done.stdout.strip().splitlines()[-1])

    assert [run("2.0"), run("2.0"), run("3.0")] == [[2.0, 0], [2.0, 1], [3.0, 0]]


def test_the_user_digest_follows_the_kernels_a_module_imports(tmp_path, monkeypatch):
    """Across top-level modules the digest covers the module a kernel's module imports kernels
    from (``import userlib`` and ``userlib.h()``), not a module it does not reach."""
    (tmp_path / "userlib.py").write_text(
        "from ppc_flight.util.jit import kernel\n\n\n@kernel(inline='always')\n"
        "def h():\n    return 1.0\n")
    (tmp_path / "usermain.py").write_text(
        "import userlib\n\nfrom ppc_flight.util.jit import kernel\n\n\n@kernel\ndef g():\n"
        "    return userlib.h()\n")
    (tmp_path / "unrelated.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        import usermain
        before = jit.user_digest(usermain.g.py_func)
        (tmp_path / "unrelated.py").write_text("X = 2\n")
        assert jit.user_digest(usermain.g.py_func) == before
        (tmp_path / "userlib.py").write_text((tmp_path / "userlib.py").read_text()
                                             .replace("1.0", "2.0"))
        assert jit.user_digest(usermain.g.py_func) != before
    finally:
        for name in ("usermain", "userlib"):
            sys.modules.pop(name, None)


def _car_plan(cfg, evaluator):
    from ppc_flight.carhill.problem import CarModel
    from ppc_flight.core import FilterState, PriorMixture, Replicates, SamePlanner, StepSchedule
    model = CarModel(cfg)
    rng = np.random.default_rng(3)
    post = FilterState(model.sample_initial(20, rng), np.full(20, 0.05), 0.0, 20.0)
    planner = SamePlanner(evaluator.problem, model, cfg.planner.same, evaluator,
                          StepSchedule(hold=40, every=40).rho_sequence(120))
    y = model.observe(np.array(cfg.model.start), rng)
    return planner.run(np.zeros((20, 1)), Replicates(post, PriorMixture(model)), y, rng)


@pytest.mark.parametrize("batched", [True, False])
def test_a_problems_block_is_disk_cacheable_and_gives_the_generic_blocks_chains(tiny_car, batched):
    """The block specialised to the car's kernels compiles without dynamic globals (so numba
    saves it) and plans exactly what the generic block with the kernels as arguments plans."""
    from ppc_flight.carhill.problem import CarHorizon
    from ppc_flight.core import InProcessEvaluator
    problem = CarHorizon(tiny_car)
    cached = InProcessEvaluator(problem, batch_iterations=batched)
    generic = InProcessEvaluator(problem, batch_iterations=batched)
    bound = ((problem.kernel, problem.kernel_each) if batched
             else (problem.kernel, no_anticipation))
    function = same_kernels.run_block_batched if batched else same_kernels.run_block
    generic._block = lambda *args: function(*bound, *args)
    (a, da), (b, db) = _car_plan(tiny_car, cached), _car_plan(tiny_car, generic)
    for field in ("u", "x0", "v", "log_reward"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert np.array_equal(da.log_reward_proposed, db.log_reward_proposed, equal_nan=True)
    assert cached._block.overloads, "the specialised block was not compiled"
    for compiled in cached._block.overloads.values():
        assert not compiled.library.has_dynamic_globals
    assert specialised_block(*(("run_block_batched",) if batched else ("run_block",)),
                             *bound) is cached._block


def test_a_kernel_not_importable_by_its_name_gets_the_generic_block():
    @kernel(cache=False)
    def local_kernel(x0, v, u, params, memo, out):
        out[:] = 0.0
    assert specialised.importable_name(local_kernel) is None
    assert specialised.importable_name(no_anticipation) == ("ppc_flight.core.model",
                                                            "no_anticipation")
    block = specialised_block("run_block", local_kernel, no_anticipation)
    assert not hasattr(block, "overloads")          # a plain function around the generic kernel
    with pytest.raises(ValueError, match="run_block_batched"):
        specialised_block("run_blocks", local_kernel, no_anticipation)


def test_a_second_process_loads_the_block_from_the_disk_cache():
    """What the first process compiled, a second one loads: no compilation of the block."""
    script = ("import sys, json; sys.path.insert(0, %r)\n"
              "from test_kernel_cache import _car_plan\n"
              "from ppc_flight.carhill.config import load_config\n"
              "from ppc_flight.carhill.problem import CarHorizon\n"
              "from ppc_flight.core import InProcessEvaluator\n"
              "cfg = load_config('hard')\n"
              "ev = InProcessEvaluator(CarHorizon(cfg))\n"
              "_car_plan(cfg, ev)\n"
              "stats = ev._block.stats\n"
              "print(json.dumps([sum(stats.cache_hits.values()), sum(stats.cache_misses.values())]))\n"
              % str(Path(__file__).parent))
    runs = [json.loads(subprocess.run([sys.executable, "-c", script], capture_output=True,
                                      text=True, check=True).stdout.strip().splitlines()[-1])
            for _ in range(2)]
    assert runs[1] == [1, 0], runs
