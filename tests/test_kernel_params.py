"""The kernels' numbers derived from a problem's validated config (:mod:`ppc_flight.util.
kernel_params`): every number of the chosen sections under its own name, equal to the config's;
an edit of the config reaches the kernels; the type is refused where numba's disk cache could not
load it; and a kernel taking it is loaded from the disk cache by the next process."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import textwrap
import typing
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pytest

from ppc_flight.pendulum.config import load_config
from ppc_flight.pendulum.problem import PendulumParams, setting, transition
from ppc_flight.util.kernel_params import kernel_params
from ppc_flight.util.validation import Validated, param

CFG = load_config()
ROOT = Path(__file__).resolve().parents[1]


def test_the_fields_are_the_numbers_of_the_sections_with_the_configs_values():
    p = PendulumParams.of(CFG)
    want = {}
    for section in (CFG.model, CFG.reward):
        hints = typing.get_type_hints(type(section))
        want.update({f.name: getattr(section, f.name) for f in dataclasses.fields(section)
                     if hints[f.name] in (float, int, bool)})
    assert p._asdict() == want
    assert all(type(v) is type(want[k]) for k, v in p._asdict().items())
    assert "start" not in p._fields and "steps" not in p._fields      # a tuple; another section
    assert kernel_params("PendulumParams", type(CFG), "model", "reward",
                         module="ppc_flight.pendulum.problem") is PendulumParams


def test_an_edit_of_the_config_changes_what_the_kernels_get():
    heavier = replace(CFG, model=replace(CFG.model, mass_kg=2.5),
                      reward=replace(CFG.reward, scale=7.0))
    s, t = setting(CFG), setting(heavier)
    assert t.model.params.mass_kg == 2.5 and t.problem.params.scale == 7.0
    assert s.model.params.mass_kg == CFG.model.mass_kg
    x, u, v = np.array([[0.3, 0.1]]), np.array([[1.5]]), np.zeros((1, 2))
    out_s, out_t = np.empty((1, 2)), np.empty((1, 2))
    transition(x, u, v, s.model.params, out_s)
    transition(x, u, v, t.model.params, out_t)
    assert out_t[0, 1] != out_s[0, 1]                   # a heavier bob turns slower


@dataclass(frozen=True)
class _A(Validated):
    dt_s: float = param(0.1, doc="step, s")


@dataclass(frozen=True)
class _Both(Validated):
    model: _A = field(default_factory=_A)
    reward: _A = field(default_factory=_A)
    label: str = param("x", doc="no number")


def test_ambiguous_names_unknown_sections_and_unbound_types_are_refused():
    with pytest.raises(TypeError, match=r"model.dt_s and reward.dt_s would both be p.dt_s"):
        kernel_params("Both", _Both, "model", "reward")
    with pytest.raises(TypeError, match="has no section 'planner'"):
        kernel_params("Both", _Both, "planner")
    with pytest.raises(TypeError, match="has no number"):
        kernel_params("Both", _Both)
    local = kernel_params("Local", _Both, "model")         # not bound in this module as Local
    with pytest.raises(TypeError, match="bind it at module level"):
        local.of(_Both())


USER = '''
from dataclasses import dataclass, field

from ppc_flight.util.jit import kernel
from ppc_flight.util.kernel_params import kernel_params
from ppc_flight.util.validation import Validated, param


@dataclass(frozen=True)
class Model(Validated):
    gain: float = param(2.0, doc="gain")
    offset: float = param(1.0, doc="offset")


@dataclass(frozen=True)
class Config(Validated):
    model: Model = field(default_factory=Model)


Params = kernel_params("Params", Config, "model")


@kernel
def affine(p, x):
    return p.gain * x + p.offset
'''


def test_a_kernel_taking_the_type_is_loaded_from_the_disk_cache_by_the_next_process(tmp_path):
    (tmp_path / "userprob").mkdir()
    (tmp_path / "userprob" / "__init__.py").write_text(textwrap.dedent(USER))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)]),
           "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONDONTWRITEBYTECODE": "1"}
    script = ("import json\nfrom userprob import Config, Params, affine\n"
              "value = affine(Params.of(Config()), 3.0)\n"
              "print(json.dumps([value, sum(affine.stats.cache_hits.values())]))")

    def run() -> list:
        done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                              text=True, check=True)
        return json.loads(done.stdout.strip().splitlines()[-1])

    assert [run(), run()] == [[7.0, 0], [7.0, 1]]
