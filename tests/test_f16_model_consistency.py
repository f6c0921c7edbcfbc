"""Consistency of the F-16 model: batching, an independent numpy implementation, mirror
symmetry, RK4 order, trim hold, and the rollout API."""

import numpy as np
import pytest
from numba import njit

from f16_numpy_reference import xdot_numpy
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.trim import trim_level

# lateral-directional states/inputs that change sign in the mirror image (x-z plane)
MIRROR_X = np.array([1, 1, -1, -1, 1, -1, -1, 1, -1, 1, -1, 1, 1.0])
MIRROR_U = np.array([1, 1, -1, -1.0])


def _random_states(rng, n):
    """States over (and beyond) every table range: extrapolation, stratosphere, afterburner."""
    x = np.zeros((n, 13))
    x[:, sl.VT] = rng.uniform(150.0, 1300.0, n)
    x[:, sl.ALPHA] = np.radians(rng.uniform(-15.0, 50.0, n))
    x[:, sl.BETA] = np.radians(rng.uniform(-35.0, 35.0, n))
    x[:, sl.PHI:sl.PSI + 1] = rng.uniform(-1.2, 1.2, (n, 3))
    x[:, sl.P:sl.R + 1] = rng.uniform(-1.0, 1.0, (n, 3))
    x[:, sl.PN:sl.PE + 1] = rng.uniform(-1e4, 1e4, (n, 2))
    x[:, sl.H] = rng.uniform(-500.0, 55000.0, n)
    x[:, sl.POW] = rng.uniform(0.0, 100.0, n)
    u = np.column_stack([rng.uniform(0, 1, n), rng.uniform(-28, 28, n), rng.uniform(-23, 23, n),
                         rng.uniform(-32, 32, n)])
    return x, u


def test_batched_equals_per_row_and_numpy_reference():
    rng = np.random.default_rng(np.random.SeedSequence(3))
    x, u = _random_states(rng, 200)
    batched = sl.derivative(x, u, xcg=0.3)
    rows = np.array([sl.derivative(xi, ui, xcg=0.3) for xi, ui in zip(x, u)])
    np.testing.assert_array_equal(batched, rows)
    reference = xdot_numpy(x, u, xcg=0.3)
    np.testing.assert_allclose(batched, reference, rtol=1e-10, atol=1e-9)
    # a single u row is broadcast over the batch
    np.testing.assert_array_equal(sl.derivative(x, u[0]), sl.derivative(x, np.tile(u[0], (200, 1))))


@pytest.mark.parametrize("case", ["beta", "controls"])
def test_mirror_symmetry(case):
    """The x-z mirror image of the state/inputs gives the mirrored derivative.

    Two asymmetries are physical or in the data and are excluded: the engine's angular momentum
    (he) and the control-derivative tables DLDA..DNDR, which are not even in beta.  So: he = 0,
    and either beta != 0 with centred ailerons/rudder, or beta = 0 with any controls.
    """
    rng = np.random.default_rng(np.random.SeedSequence(11))
    x, u = _random_states(rng, 100)
    if case == "beta":
        u[:, sl.AILERON] = u[:, sl.RUDDER] = 0.0
    else:
        x[:, sl.BETA] = 0.0
    params = sl.F16Params(engine_momentum_slugft2ps=0.0)
    xdot = sl.derivative(x, u, params=params)
    mirrored = sl.derivative(x * MIRROR_X, u * MIRROR_U, params=params)
    np.testing.assert_allclose(mirrored, xdot * MIRROR_X, rtol=1e-12, atol=1e-10)
    # the mirror is not trivially satisfied: the lateral derivatives are non-zero
    assert np.min(np.abs(xdot[:, [sl.BETA, sl.P, sl.R]]).max(axis=0)) > 1e-2


def test_engine_momentum_breaks_mirror_symmetry():
    x = np.array([500.0, 0.1, 0.0, 0.0, 0.1, 0.0, 0.0, 0.3, 0.0, 0, 0, 5000.0, 20.0])
    u = np.array([0.3, -1.0, 0.0, 0.0])
    xdot = sl.derivative(x, u)  # he = 160 slug ft^2/s: pitching alone produces roll and yaw
    c = sl.BOOK_INERTIA_CONSTANTS
    assert xdot[sl.P] == pytest.approx(c[3] * 160.0 * 0.3, rel=1e-12)
    assert xdot[sl.R] == pytest.approx(c[8] * 160.0 * 0.3, rel=1e-12)
    free = sl.derivative(x, u, params=sl.F16Params(engine_momentum_slugft2ps=0.0))
    assert free[sl.P] == 0.0 and free[sl.R] == 0.0


def test_rk4_is_fourth_order():
    """Smooth manoeuvre (alpha stays within the 0-5 deg cell, centred lateral controls)."""
    t = trim_level(502.0, 0.0)
    x0 = t.x.copy()
    x0[[sl.BETA, sl.PHI, sl.P, sl.R]] = [0.03, 0.1, 0.1, 0.05]
    u = t.u.copy()
    u[sl.ELEVATOR] -= 0.3
    horizon = 2.56
    scale = np.array([500, 1, 1, 1, 1, 1, 1, 1, 1, 1000, 1000, 1000, 100.0])
    finals = {}
    for n in (32, 64, 128, 2048):
        traj = sl.simulate(x0, u[None], dt=horizon / n, steps_per_control=n, every_step=True)
        assert np.degrees(traj[:, sl.ALPHA]).min() > 0.0 and np.degrees(traj[:, sl.ALPHA]).max() < 5.0
        finals[n] = traj[-1]
    err = {n: np.max(np.abs(finals[n] - finals[2048]) / scale) for n in (32, 64, 128)}
    for coarse, fine in ((32, 64), (64, 128)):
        order = np.log2(err[coarse] / err[fine])
        assert 3.7 < order < 4.3, (coarse, order)


def test_trimmed_state_holds_for_10_s():
    t = trim_level(502.0, 0.0, xcg=0.35)
    traj = sl.simulate(t.x, np.tile(t.u, (20, 1)), dt=0.02, steps_per_control=25, xcg=0.35,
                       every_step=True)
    assert traj.shape == (501, 13)
    expected = np.tile(t.x, (501, 1))
    expected[:, sl.PN] = 502.0 * 0.02 * np.arange(501)
    drift = np.abs(traj - expected)
    # an exact equilibrium: only round-off (measured: 1.5e-11 ft north, 6e-12 ft altitude)
    assert drift[:, sl.VT].max() < 1e-9 and drift[:, sl.H].max() < 1e-6
    assert drift[:, sl.PN].max() < 1e-6 and drift[:, sl.ALPHA].max() < 1e-12
    # the book's rounded trim (4-5 digits) starts a slow phugoid: small, bounded drift in 10 s
    xb = t.x.copy()
    xb[sl.ALPHA] = xb[sl.THETA] = 0.03691
    xb[sl.POW] = sl.tgear(0.1385)
    tb = sl.simulate(xb, np.tile([0.1385, -0.7588, 0.0, 0.0], (20, 1)), steps_per_control=25,
                     every_step=True)
    assert 1e-3 < np.abs(tb[:, sl.VT] - 502.0).max() < 0.1      # measured 0.015 ft/s
    assert 1e-2 < np.abs(tb[:, sl.H]).max() < 1.0               # measured 0.09 ft


def test_simulate_sample_and_hold_and_saturation():
    rng = np.random.default_rng(np.random.SeedSequence(5))
    t = trim_level(600.0, 3000.0)
    b, n, s = 3, 4, 5
    x0 = np.tile(t.x, (b, 1))
    u = t.u + rng.normal(0.0, [0.05, 1.0, 1.0, 1.0], (b, n, 4))
    at_controls = sl.simulate(x0, u, steps_per_control=s)
    every = sl.simulate(x0, u, steps_per_control=s, every_step=True)
    assert at_controls.shape == (b, n + 1, 13) and every.shape == (b, n * s + 1, 13)
    np.testing.assert_array_equal(every[:, ::s], at_controls)
    np.testing.assert_array_equal(at_controls[:, 0], x0)
    # one row, stepped by hand with the held control
    x = x0[1].copy()
    m = sl.model_vector()
    work = np.empty((5, 13))
    for k in range(n):
        for _ in range(s):
            sl.rk4_step(x, u[1, k], m, 0.02, x, work)
    np.testing.assert_allclose(at_controls[1, -1], x, rtol=1e-13, atol=1e-10)
    # unbatched call, and saturation to the limits
    np.testing.assert_array_equal(sl.simulate(x0[0], u[0], steps_per_control=s), at_controls[0])
    wild = u.copy()
    wild[..., sl.ELEVATOR] = 90.0
    clipped = u.copy()
    clipped[..., sl.ELEVATOR] = 25.0
    np.testing.assert_array_equal(sl.simulate(x0, wild, steps_per_control=s),
                                  sl.simulate(x0, clipped, steps_per_control=s))


@njit(cache=True)
def _user_kernel(x, u, model):
    out = np.empty((x.shape[0], 13))
    for i in range(x.shape[0]):
        sl.xdot_row(x[i], u[i], model, out[i])
    return out


def test_xdot_row_is_callable_from_other_numba_kernels():
    rng = np.random.default_rng(np.random.SeedSequence(8))
    x, u = _random_states(rng, 10)
    np.testing.assert_array_equal(_user_kernel(x, u, sl.model_vector(xcg=0.32)),
                                  sl.derivative(x, u, xcg=0.32))


def test_ieee_division_changes_no_number_of_the_derivative():
    """The derivative is compiled with IEEE division (``util.jit``); compiled with numba's
    default error model (a zero check before each division) it gives the same bits on states
    over every table range."""
    checked_division = njit(error_model="python")(sl.xdot_row.py_func)
    model = sl.model_vector(xcg=0.3)
    rng = np.random.default_rng(np.random.SeedSequence(21))
    x, u = _random_states(rng, 4000)
    ieee, checked = np.empty(13), np.empty(13)
    for i in range(x.shape[0]):
        sl.xdot_row(x[i], u[i], model, ieee)
        checked_division(x[i], u[i], model, checked)
        np.testing.assert_array_equal(ieee, checked)


def test_a_zero_divisor_gives_a_non_finite_derivative_not_an_exception():
    x, u = _random_states(np.random.default_rng(3), 1)
    x[0, sl.VT] = 0.0
    out = np.empty(13)
    sl.xdot_row(x[0], u[0], sl.model_vector(), out)
    assert not np.all(np.isfinite(out))
    with pytest.raises(ZeroDivisionError):
        njit(error_model="python")(sl.xdot_row.py_func)(x[0], u[0], sl.model_vector(), out)
