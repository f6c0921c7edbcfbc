"""experiments/model_mismatch.py writes a complete mismatch table (and the calibrated column)."""

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "model_mismatch.py"


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    spec = importlib.util.spec_from_file_location("model_mismatch", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path_factory.mktemp("mismatch")
    assert module.main(["--out", str(out), "--calibrate"]) == 0
    assert (out / "mismatch.png").stat().st_size > 10_000
    assert (out / "calibration.toml").read_text().count("_gain = ") == 2
    return module, json.loads((out / "mismatch.json").read_text())


def test_table_is_complete(result):
    module, r = result
    assert set(r["mismatch"]) == set(module.MANOEUVRES)
    names = {q[0] for q in module.QUANTITIES}
    assert {"vt_fps", "alpha_deg", "theta_deg", "phi_deg", "psi_deg", "h_ft"} <= names
    for m in r["mismatch"].values():
        for pair in ("sl_vs_f16sl", "sl_vs_f16", "sl_cal_vs_f16"):
            assert set(m[pair]["abs"]) == names == set(m[pair]["response"])
            assert m[pair]["steps_compared"] == 1201
    for model in ("sl", "f16sl", "f16"):
        assert {"alpha_deg", "elevator_deg", "throttle", "thrust_lbf"} <= set(r["trims"][model])


def test_numbers_make_sense(result):
    _, r = result
    t = r["trims"]
    # the book model and its JSBSim twin trim alike; the stock f16 does not
    assert abs(t["sl"]["alpha_deg"] - t["f16sl"]["alpha_deg"]) < 0.01
    assert abs(t["sl"]["throttle"] - t["f16sl"]["throttle"]) < 1e-3
    assert abs(t["f16"]["alpha_deg"] - 1.459) < 0.02 and abs(t["f16"]["thrust_lbf"] - 2982) < 20
    ail = r["mismatch"]["aileron_doublet"]
    assert ail["sl_vs_f16sl"]["abs"]["phi_deg"] < 0.2 < 5.0 < ail["sl_vs_f16"]["abs"]["phi_deg"]
    assert ail["sl_cal_vs_f16"]["abs"]["phi_deg"] < 0.1 * ail["sl_vs_f16"]["abs"]["phi_deg"]
    assert 0.2 < r["calibration"]["aileron_gain"] < 0.5     # roll power ~0.35x
    assert 0.35 < r["calibration"]["rudder_gain"] < 0.75    # rudder ~0.52x
