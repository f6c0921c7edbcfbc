"""The optional models of a horizon problem measured against its kernel
(:func:`ppc_flight.core.model.check_optional_model`, :func:`ppc_flight.harness.experiment.check_models`):
the shipped pendulum's CasADi model is equal to rounding, an altered one is refused with its gap,
the same one declared approximate is accepted and its gap reported (stderr, compare.md)."""

from __future__ import annotations

import numpy as np
import pytest

ca = pytest.importorskip("casadi", reason="the pendulum's CasADi model needs CasADi")

from ppc_flight.core.model import (ProblemContractError, StagewiseModel,  # noqa: E402
                                   check_optional_model)
from ppc_flight.harness.comparison import table  # noqa: E402
from ppc_flight.harness.experiment import Experiment, check_models  # noqa: E402
from ppc_flight.pendulum import problem as pendulum  # noqa: E402
from ppc_flight.pendulum.config import load_config  # noqa: E402


def scaled_symbolic(factor: float, approximate: bool):
    """The pendulum's CasADi model with its node cost scaled by ``factor``."""
    shipped = pendulum.symbolic

    def symbolic(p):
        model = shipped(p)
        x = ca.SX.sym("x", 2)
        node_cost = ca.Function("scaled", [x], [factor * model.node_cost(x)])
        return model._replace(node_cost=node_cost, approximate=approximate)
    return symbolic


def pendulum_stages(p, factor: float = 1.0) -> StagewiseModel:
    """The pendulum one interval at a time (v = 0), its reward as residuals, the rate residual
    scaled by ``factor``."""
    def step(x, z, u, i):
        th, thd = pendulum.advance(z[0, 0], z[0, 1], u[0, 0], p)
        a = pendulum.wrap(th)
        r = np.sqrt(p.scale) * np.array([a, factor * np.sqrt(p.rate_weight) * thd,
                                         np.sqrt(p.torque_weight) * u[0, 0]])
        return np.array([[th, thd]]), r[None]
    return StagewiseModel(nz=2, nr=3, start=lambda x: np.asarray(x, float).copy(), step=step,
                          names=("angle", "rate", "torque"))


def draws(setting, n=16, seed=0):
    rng = np.random.default_rng(seed)
    p = setting.problem
    return (setting.model.sample_initial(n, rng),
            rng.uniform(p.u_low, p.u_high, (n, p.horizon, p.nu)), rng)


def test_the_shipped_pendulum_models_equal_the_kernel_to_rounding():
    cfg = load_config(None)
    [record] = check_models(Experiment("pendulum", cfg), ["ppc", "nmpc"])
    assert record["model"] == "symbolic" and record["controllers"] == ["nmpc"]
    assert record["gap"] < 1e-12 and record["draws"] == 32
    assert not record["approximate"] and record["disagreements"] == 0
    s = pendulum.setting(cfg)
    s.problem.stagewise = lambda: pendulum_stages(s.problem.params)
    gap = check_optional_model(s.problem, "stagewise", *draws(s))
    assert gap.gap < 1e-12 and gap.draws == 16


def test_an_altered_model_is_refused_with_its_gap(monkeypatch):
    monkeypatch.setattr(pendulum, "symbolic", scaled_symbolic(1.01, approximate=False))
    with pytest.raises(ProblemContractError, match=r"^problem pendulum: symbolic\(\) "
                       r"\(SymbolicModel\) differs from the kernel's log-reward by 0\.01 relative"
                       r" \(over 32 random draws") as e:
        check_models(Experiment("pendulum", load_config(None)), ["nmpc"])
    assert "\n" not in str(e.value)
    s = pendulum.setting(load_config(None))
    s.problem.stagewise = lambda: pendulum_stages(s.problem.params, factor=1.1)
    with pytest.raises(ProblemContractError, match=r"stagewise\(\) \(StagewiseModel\) differs "
                                                   r"from the kernel's log-reward by 0\.0\d+ "):
        check_optional_model(s.problem, "stagewise", *draws(s))


def test_an_altered_model_declared_approximate_is_accepted_and_reported(monkeypatch, capsys):
    monkeypatch.setattr(pendulum, "symbolic", scaled_symbolic(1.01, approximate=True))
    experiment = Experiment("pendulum", load_config(None))
    [record] = check_models(experiment, ["nmpc"])
    assert record["approximate"] and record["gap"] == pytest.approx(0.01, rel=1e-3)
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["problem pendulum: symbolic() (declared approximate): max relative gap 0.01 "
                   "to the kernel over 32 draws (used by nmpc)"]
    md = table(experiment, {"rows": [], "models": [record], "budget_unit": "ms"})
    assert ("The problem's symbolic() (used by nmpc), declared approximate: max relative gap "
            "0.01 to the kernel's log-reward over 32 random draws.") in md
