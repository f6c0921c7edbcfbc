"""Stevens & Lewis Table 3.5-2 check case and the table layout of the F-16 model."""

import numpy as np
import pytest

from ppc_flight.errors import PPCInputError
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft import tables as tb

X_CHECK = np.array([500.0, 0.5, -0.2, -1.0, 1.0, -1.0, 0.7, -0.8, 0.9, 1000.0, 900.0, 10000.0, 90.0])
U_CHECK = np.array([0.9, 20.0, -15.0, -20.0])
XDOT_CHECK = np.array([-75.23724, -0.8813491, -0.4759990, 2.505734, 0.3250820, 2.145926,
                       12.62679, 0.9649671, 0.5809759, 342.4439, -266.7707, 248.1241, -58.68999])


def test_table_3_5_2_all_derivatives():
    xdot = sl.derivative(X_CHECK, U_CHECK, xcg=0.4)
    assert xdot.shape == (13,)
    np.testing.assert_allclose(xdot, XDOT_CHECK, rtol=1e-5, atol=0.0)


def test_check_case_needs_the_consistent_mass():
    # The book's text says 25,000 lb; its table is computed with rm = 1/mass = 1.57e-3.
    heavy = sl.F16Params(weight_lb=25000.0)
    vtdot = sl.derivative(X_CHECK, U_CHECK, xcg=0.4, params=heavy)[sl.VT]
    assert vtdot == pytest.approx(-64.5, abs=0.1)
    assert sl.F16Params().weight_lb == pytest.approx(20490.4, abs=0.1)


def test_xcg_argument_overrides_params():
    p = sl.F16Params(xcg=0.4)
    np.testing.assert_array_equal(sl.derivative(X_CHECK, U_CHECK, params=p),
                                  sl.derivative(X_CHECK, U_CHECK, xcg=0.4))
    assert not np.array_equal(sl.derivative(X_CHECK, U_CHECK, xcg=0.3, params=p),
                              sl.derivative(X_CHECK, U_CHECK, params=p))


def test_table_grids_and_shapes():
    assert tb.ALPHA_DEG.tolist() == list(range(-10, 50, 5))
    assert tb.BETA_DEG.tolist() == list(range(-30, 40, 10))
    assert tb.BETA_ABS_DEG.tolist() == list(range(0, 35, 5))
    assert tb.ELEVATOR_DEG.tolist() == [-24, -12, 0, 12, 24]
    assert tb.ALT_FT.tolist() == list(range(0, 60000, 10000))
    np.testing.assert_allclose(tb.MACH, [0, 0.2, 0.4, 0.6, 0.8, 1.0])
    for t, shape in [(tb.CX, (12, 5)), (tb.CM, (12, 5)), (tb.CZ, (12,)), (tb.CL, (12, 7)),
                     (tb.CN, (12, 7)), (tb.DLDA, (12, 7)), (tb.DLDR, (12, 7)),
                     (tb.DNDA, (12, 7)), (tb.DNDR, (12, 7)), (tb.DAMP, (12, 9)),
                     (tb.THRUST_IDLE, (6, 6)), (tb.THRUST_MIL, (6, 6)), (tb.THRUST_MAX, (6, 6))]:
        assert t.shape == shape and t.dtype == np.float64
    # orientation: sea-level static military thrust 12,680 lbf; Cmq(-5 deg) as printed.
    assert tb.THRUST_MIL[0, 0] == 12680.0 and tb.THRUST_MIL[5, 0] == 1400.0
    assert tb.DAMP[1, tb.DAMP_NAMES.index("Cmq")] == -0.540
    assert tb.DAMP[11, tb.DAMP_NAMES.index("CYp")] == -2.27
    assert np.all(tb.CL[:, 0] == 0.0) and np.all(tb.CN[:, 0] == 0.0)


def test_engine_pieces():
    assert sl.tgear(0.77) == pytest.approx(50.0, abs=0.01)
    assert sl.tgear(1.0) == pytest.approx(100.0)
    for t in (0.1, 0.5, 0.76, 0.9, 1.0):
        assert sl.tgear_inverse(sl.tgear(t)) == pytest.approx(t, abs=1e-12)
    assert sl.power_rate(90.0, sl.tgear(0.9)) == pytest.approx(5.0 * (sl.tgear(0.9) - 90.0))
    assert sl.power_rate(20.0, 80.0) == pytest.approx((1.9 - 0.036 * 40.0) * 40.0)  # to 60
    assert sl.power_rate(60.0, 10.0) == pytest.approx(5.0 * (40.0 - 60.0))
    m = sl.model_vector()
    assert sl.thrust(50.0, 0.0, 0.0, m) == 12680.0
    assert sl.thrust(100.0, 0.0, 0.0, m) == 20000.0
    assert sl.thrust(0.0, 10000.0, 0.6, m) == -710.0
    mach, qbar = sl.air_data(500.0, 0.0)
    assert qbar == pytest.approx(0.5 * 2.377e-3 * 500.0 ** 2)
    assert mach == pytest.approx(500.0 / np.sqrt(1.4 * 1716.3 * 519.0))


def test_bad_shapes_raise_input_error():
    with pytest.raises(PPCInputError, match="x must have shape"):
        sl.derivative(np.zeros(12), U_CHECK)
    with pytest.raises(PPCInputError, match="rows"):
        sl.derivative(np.tile(X_CHECK, (3, 1)), np.tile(U_CHECK, (2, 1)))
    with pytest.raises(PPCInputError, match="u must have shape"):
        sl.simulate(np.tile(X_CHECK, (2, 1)), np.zeros((3, 5, 4)))
