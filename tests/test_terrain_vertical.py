"""Vertical profile: the forward/backward envelope equals the LP optimum (scipy linprog)."""

import numpy as np
import pytest
from scipy.optimize import linprog

from ppc_flight.terrain.vertical import (clearance_bounds, envelope_profile, load_factor_g,
                                         load_limited_profile, push_bound_g, second_derivative)


def _lp(lower, ds, tan_climb, tan_dive):
    """min sum a  s.t.  a >= lower, a[i+1]-a[i] <= tan_climb ds, a[i]-a[i+1] <= tan_dive ds."""
    n = lower.size
    rows, rhs = [], []
    for i in range(n - 1):
        r = np.zeros(n)
        r[i + 1], r[i] = 1.0, -1.0
        rows.append(r.copy())
        rhs.append(tan_climb * ds[i])
        rows.append(-r)
        rhs.append(tan_dive * ds[i])
    res = linprog(np.ones(n), A_ub=np.array(rows), b_ub=np.array(rhs),
                  bounds=[(lo, None) for lo in lower], method="highs")
    assert res.success
    return res.x


@pytest.mark.parametrize("seed", range(5))
def test_envelope_equals_lp_solution(seed):
    rng = np.random.default_rng(seed)
    n = 40
    lower = np.cumsum(rng.normal(0.0, 30.0, n)) + 500.0
    ds = rng.uniform(5.0, 50.0, n - 1)
    tan_climb, tan_dive = np.tan(np.radians(rng.uniform(3, 20))), np.tan(np.radians(rng.uniform(3, 20)))
    a = envelope_profile(lower, ds, tan_climb, tan_dive)
    np.testing.assert_allclose(a, _lp(lower, ds, tan_climb, tan_dive), atol=1e-6)
    # feasibility, independently
    assert np.all(a >= lower - 1e-12)
    assert np.all(np.diff(a) <= tan_climb * ds + 1e-9)
    assert np.all(-np.diff(a) <= tan_dive * ds + 1e-9)


def test_asymmetric_limits_shape_a_single_peak():
    lower = np.zeros(21)
    lower[10] = 100.0
    ds = np.full(20, 10.0)
    a = envelope_profile(lower, ds, 0.5, 0.25)
    # climb at 0.5 m/m before the peak, dive at 0.25 m/m after it
    np.testing.assert_allclose(a[:11], np.maximum(0.0, 100.0 - 5.0 * (10 - np.arange(11))))
    np.testing.assert_allclose(a[10:], np.maximum(0.0, 100.0 - 2.5 * np.arange(11)))


def test_clearance_bounds_take_both_adjacent_chords():
    chord_max = np.array([10.0, 30.0, 20.0])
    np.testing.assert_allclose(clearance_bounds(chord_max, 50.0), [60.0, 80.0, 80.0, 70.0])


def _random_problem(seed, n=60):
    rng = np.random.default_rng(seed)
    lower = np.cumsum(rng.normal(0.0, 8.0, n)) + 500.0
    lower[rng.integers(0, n, 4)] += 60.0                   # sharp spikes: the curvature binds
    ds = rng.uniform(5.0, 12.0, n - 1)
    tan_climb, tan_dive = np.tan(np.radians(rng.uniform(8, 20, 2)))
    return lower, ds, tan_climb, tan_dive


def _dense_lp(lower, ds, tan_climb, tan_dive, pull, push):
    """The same LP written out independently (dense rows, weights from the trapezoid rule)."""
    n = lower.size
    rows, rhs = [], []
    for i in range(n - 1):
        r = np.zeros(n)
        r[i + 1], r[i] = 1.0, -1.0
        rows += [r, -r]
        rhs += [tan_climb * ds[i], tan_dive * ds[i]]
    for i in range(1, n - 1):
        r = np.zeros(n)
        r[i + 1], r[i], r[i - 1] = 1.0 / ds[i], -1.0 / ds[i] - 1.0 / ds[i - 1], 1.0 / ds[i - 1]
        h = 0.5 * (ds[i] + ds[i - 1])
        rows += [r, -r]
        rhs += [pull * h, push * h]
    w = np.zeros(n)
    w[:-1] += 0.5 * ds
    w[1:] += 0.5 * ds
    res = linprog(w, A_ub=np.array(rows), b_ub=np.array(rhs),
                  bounds=[(lo, None) for lo in lower], method="highs")
    assert res.success
    return res.x, w


@pytest.mark.parametrize("seed", range(4))
def test_load_limited_profile_solves_the_lp_and_keeps_every_limit(seed):
    lower, ds, tan_climb, tan_dive = _random_problem(seed)
    pull, push = 3.0 * 9.80665 / 166.7 ** 2, 1.5 * 9.80665 / 166.7 ** 2
    a = load_limited_profile(lower, ds, tan_climb, tan_dive, pull, push)
    ref, w = _dense_lp(lower, ds, tan_climb, tan_dive, pull, push)
    # the optimum's value (margins of 1e-4 relative cost at most that on the objective)
    assert w @ a == pytest.approx(w @ ref, rel=1e-5)
    assert np.all(a >= lower)
    m = np.diff(a) / ds
    assert m.max() <= tan_climb and -m.min() <= tan_dive
    bend = np.diff(m) / (0.5 * (ds[1:] + ds[:-1]))
    assert bend.max() <= pull and -bend.min() <= push
    assert bend.max() > 0.99 * pull and -bend.min() > 0.99 * push      # the limits do bind here
    # the angle-only envelope is the least element of a larger set: below everywhere
    assert np.all(a >= envelope_profile(lower, ds, tan_climb, tan_dive) - 1e-9)


def test_loose_load_limits_give_the_envelope():
    lower, ds, tan_climb, tan_dive = _random_problem(7)
    a = load_limited_profile(lower, ds, tan_climb, tan_dive, 1e3, 1e3)
    np.testing.assert_allclose(a, envelope_profile(lower, ds, tan_climb, tan_dive), atol=1e-6)


def test_load_factor_of_a_circular_arc():
    """A pull-up arc of radius R flown at ground speed V: a'' = 1 / R at gamma = 0, so n = 1 +
    V^2 / (g R) at the bottom; a straight climb has n = cos(gamma)."""
    radius, v = 944.0, 600.0 / 3.6
    s = np.linspace(-50.0, 50.0, 11)
    n = load_factor_g(s ** 2 / (2.0 * radius), s, v)
    assert n[5] == pytest.approx(1.0 + v ** 2 / (9.80665 * radius), rel=1e-9)
    np.testing.assert_allclose(load_factor_g(0.25 * s, s, v), np.cos(np.arctan(0.25)), rtol=1e-12)
    np.testing.assert_allclose(second_derivative(s ** 2 / (2.0 * radius), s)[1:-1], 1.0 / radius)


@pytest.mark.parametrize("push, angle", [(-1.5, 15.0), (-0.5, 15.0), (-0.2, 30.0)])
def test_push_bound_keeps_the_load_factor_at_every_angle(push, angle):
    bound = push_bound_g(push, angle)
    assert bound < 0.0
    for gamma in np.radians(np.linspace(-angle, angle, 41)):
        assert np.cos(gamma) * (1.0 + bound) - 1.0 >= push - 1e-12
