"""Vertical profile: the forward/backward envelope equals the LP optimum (scipy linprog)."""

import numpy as np
import pytest
from scipy.optimize import linprog

from ppc_flight.terrain.vertical import clearance_bounds, envelope_profile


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
