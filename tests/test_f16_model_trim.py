"""Trim of the Stevens-Lewis F-16: book Table 3.6-3 level trims, turn, pull-up, no-trim errors."""

import math

import numpy as np
import pytest

from ppc_flight.errors import PPCInputError
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.trim import trim_level, trim_pullup, trim_turn

# Stevens & Lewis Table 3.6-3, VT = 502 ft/s, h = 0: xcg -> (throttle, elevator deg, alpha rad)
BOOK_LEVEL_TRIMS = {0.30: (0.1485, -1.931, 0.03936), 0.35: (0.1385, -0.7588, 0.03691),
                    0.38: (0.1325, -0.0559, 0.03544)}


def _decimals(printed: float) -> int:
    text = repr(printed)
    return len(text.split(".")[1]) if "." in text else 0


@pytest.mark.parametrize("xcg", sorted(BOOK_LEVEL_TRIMS))
def test_level_trim_matches_book_to_printed_precision(xcg):
    t = trim_level(502.0, 0.0, xcg=xcg)
    for value, printed in zip((t.u[sl.THROTTLE], t.u[sl.ELEVATOR], t.x[sl.ALPHA]),
                              BOOK_LEVEL_TRIMS[xcg]):
        digits = _decimals(printed)
        assert round(float(value), digits) == pytest.approx(printed, abs=1e-12), (xcg, value)
    assert t.x[sl.THETA] == pytest.approx(t.x[sl.ALPHA], abs=1e-12)  # gamma = 0, beta = 0
    assert t.x[sl.POW] == pytest.approx(sl.tgear(t.u[sl.THROTTLE]))
    assert np.max(np.abs(t.residual)) < 1e-9
    xdot = sl.derivative(t.x, t.u, xcg=xcg)
    np.testing.assert_allclose(xdot[[sl.VT, sl.ALPHA, sl.BETA, sl.PHI, sl.THETA, sl.P, sl.Q, sl.R,
                                     sl.H, sl.POW]], 0.0, atol=1e-8)
    assert xdot[sl.PN] == pytest.approx(502.0)


def test_climbing_trim_has_the_flight_path_angle():
    t = trim_level(600.0, 5000.0, gamma_deg=5.0)
    xdot = sl.derivative(t.x, t.u)
    assert math.degrees(math.asin(xdot[sl.H] / 600.0)) == pytest.approx(5.0, abs=1e-7)
    assert np.max(np.abs(t.residual)) < 1e-9


def test_coordinated_turn_trim():
    turn_rate = 0.1
    t = trim_turn(502.0, 0.0, turn_rate, xcg=0.3)
    xdot = sl.derivative(t.x, t.u, xcg=0.3)
    assert xdot[sl.PSI] == pytest.approx(turn_rate, abs=1e-9)
    np.testing.assert_allclose(xdot[[sl.PHI, sl.THETA, sl.VT, sl.ALPHA, sl.BETA, sl.P, sl.Q, sl.R]],
                               0.0, atol=1e-8)
    assert t.x[sl.PHI] > 0.5                      # right turn, banked right
    # coordination, gamma = 0: tan(phi) = G cos(beta)/(cos(alpha) - G sin(alpha) sin(beta))
    g_turn = turn_rate * 502.0 / 32.17
    a, b = t.x[sl.ALPHA], t.x[sl.BETA]
    assert math.tan(t.x[sl.PHI]) == pytest.approx(
        g_turn * math.cos(b) / (math.cos(a) - g_turn * math.sin(a) * math.sin(b)), rel=1e-9)
    left = trim_turn(502.0, 0.0, -turn_rate, xcg=0.3)
    assert left.x[sl.PHI] < -0.5


def test_coordinated_turn_matches_book_example():
    """Book example (Section 3.6): 0.3 rad/s coordinated turn at 502 ft/s, h = 0, xcg = 0.35."""
    book_x = np.array([502.0, 2.392628e-1, 5.061803e-4, 1.366289, 5.000808e-2, 0.0,
                       -1.499617e-2, 2.933811e-1, 6.084932e-2, 0.0, 0.0, 0.0, 6.412363e1])
    book_u = np.array([8.349601e-1, -1.481766, 9.553108e-2, -4.118124e-1])
    # the book's printed trim is an equilibrium of this model to its printed digits ...
    xdot = sl.derivative(book_x, book_u, xcg=0.35)
    assert abs(xdot[sl.VT]) < 1e-5 and np.max(np.abs(xdot[[sl.ALPHA, sl.BETA]])) < 1e-7
    assert np.max(np.abs(xdot[[sl.P, sl.Q, sl.R]])) < 1e-6
    # ... and the trim reproduces it: well-conditioned entries to 1e-5, lateral ones to 2e-3
    t = trim_turn(502.0, 0.0, 0.3, xcg=0.35)
    idx = [sl.ALPHA, sl.PHI, sl.THETA, sl.P, sl.Q, sl.R, sl.POW]
    np.testing.assert_allclose(t.x[idx], book_x[idx], rtol=1e-5)
    np.testing.assert_allclose(t.u[:2], book_u[:2], rtol=1e-5)
    np.testing.assert_allclose(t.u[2:], book_u[2:], rtol=2e-3)
    assert t.x[sl.BETA] == pytest.approx(book_x[sl.BETA], rel=2e-3)


def test_pullup_trim():
    t = trim_pullup(502.0, 0.0, 0.2, xcg=0.35)
    xdot = sl.derivative(t.x, t.u)
    assert xdot[sl.THETA] == pytest.approx(0.2, abs=1e-12)
    np.testing.assert_allclose(xdot[[sl.VT, sl.ALPHA, sl.BETA, sl.P, sl.Q, sl.R]], 0.0, atol=1e-8)
    level = trim_level(502.0, 0.0, xcg=0.35)
    assert t.x[sl.ALPHA] > level.x[sl.ALPHA] and t.u[sl.ELEVATOR] < level.u[sl.ELEVATOR]


def test_no_trim_below_stall_speed():
    with pytest.raises(PPCInputError, match="no level-flight trim"):
        trim_level(120.0, 0.0)


def test_no_trim_beyond_thrust():
    with pytest.raises(PPCInputError, match="throttle"):
        trim_level(500.0, 30000.0, gamma_deg=30.0)


def test_trim_input_validation():
    with pytest.raises(PPCInputError, match="vt_fps"):
        trim_level(-5.0, 0.0)
    with pytest.raises(PPCInputError, match="h_ft"):
        trim_level(500.0, 90000.0)
    with pytest.raises(PPCInputError, match="xcg"):
        trim_level(500.0, 0.0, xcg=0.9)
