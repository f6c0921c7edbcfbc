"""JSBSim ``f16sl`` (our XML of the book's model) against the numba Stevens-Lewis model."""

import math

import jsbsim
import numpy as np
import pytest

from ppc_flight.aircraft import f16sl
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.jsbsim_plant import LOG_COLUMNS, F16Plant, InitialCondition, PlantConfig
from ppc_flight.terrain.dem import Terrain

jsbsim.FGJSBBase().debug_lvl = 0

FLAT = Terrain.from_array(np.full((61, 61), 0.0), dx_m=500.0)
DT = 1.0 / 120.0
POS = slice(LOG_COLUMNS.index("pos_throttle"), LOG_COLUMNS.index("pos_throttle") + 4)


def test_committed_aircraft_files_equal_the_generated_ones():
    for rel, text in f16sl.generate().items():
        assert (f16sl.AIRCRAFT_DIR / "f16sl" / rel).read_text() == text, rel


def test_table_extension_reproduces_the_books_linear_extrapolation():
    grid, ext = f16sl._extend(np.array([0.0, 5.0, 10.0]), np.array([1.0, 2.0, 4.0]), 0, 10.0)
    np.testing.assert_array_equal(grid, [-10.0, 0.0, 5.0, 10.0, 20.0])
    np.testing.assert_array_equal(ext, [-1.0, 1.0, 2.0, 4.0, 8.0])


def fly(channel, amplitude):
    """10 s from trim at 600 km/h, 150 m AGL: a 1 s + 1 s doublet from t = 1 s (throttle: a step)
    through the plant's actuators; returns the JSBSim f16sl states and the S-L states driven by the
    same actuator positions (RK4 at the same step)."""
    ic = InitialCondition(east_m=FLAT.x0_m + 15_000.0, north_m=FLAT.y0_m + 15_000.0, agl_m=150.0,
                          vt_fps=600.0 / 1.09728)
    p = F16Plant(PlantConfig(aircraft="f16sl", position_noise_var_ft2=0.0), FLAT, ic,
                 np.random.default_rng(0))
    n = round(10.0 / DT)
    t = np.arange(n) * DT
    u = np.repeat(p.trim.u[None], n, axis=0)
    if channel == 0:
        u[t >= 1.0, 0] += amplitude
    else:
        u[(t >= 1.0) & (t < 2.0), channel] += amplitude
        u[(t >= 2.0) & (t < 3.0), channel] -= amplitude
    for k in range(n):
        p.step(u[k])
    log = p.log()
    x_sl = sl.simulate(p.trim.x, log.data[1:, POS], dt=DT, steps_per_control=1)
    return log.x, x_sl


def test_trims_agree():
    ic = InitialCondition(east_m=FLAT.x0_m + 15_000.0, north_m=FLAT.y0_m + 15_000.0, agl_m=150.0)
    p = F16Plant(PlantConfig(aircraft="f16sl"), FLAT, ic, np.random.default_rng(0))
    xdot = sl.derivative(p.trim.x, p.trim.u)
    assert abs(xdot[sl.VT]) < 1e-3                                  # ft/s^2
    np.testing.assert_allclose(xdot[[sl.ALPHA, sl.BETA, sl.P, sl.Q, sl.R]], 0.0, atol=2e-4)


# Tolerances (10 s, dt = 1/120 s): VT 0.1 %, angles 0.1 deg (bank 0.2 deg: the aileron doublet rolls
# 22 deg at ~50 deg/s, and JSBSim's multistep integrator vs RK4 leaves ~0.5 %), h 2 ft.
# What remains is JSBSim's round rotating earth against the book's flat one (psi ~0.045 deg in
# 10 s; JSBSim trims with 0.085 deg of bank against the Coriolis force).
@pytest.mark.parametrize("channel, amplitude", [(0, 0.3), (1, 0.5), (2, 2.0), (3, 2.0)])
def test_open_loop_responses_agree(channel, amplitude):
    xj, xs = fly(channel, amplitude)
    d = np.abs(xj - xs)
    assert np.max(d[:, sl.VT] / xs[:, sl.VT]) < 1e-3
    for k in (sl.ALPHA, sl.BETA, sl.THETA, sl.PSI):
        assert math.degrees(np.max(d[:, k])) < 0.1, sl.STATE_NAMES[k]
    assert math.degrees(np.max(d[:, sl.PHI])) < 0.2
    assert np.max(d[:, sl.H]) < 2.0
    assert np.max(d[:, sl.POW]) < 0.1
    # and the manoeuvre did something
    assert np.ptp(xs[:, [sl.VT, sl.THETA, sl.PHI, sl.PSI][channel]]) > [20.0, 0.03, 0.2, 0.03][
        channel]
