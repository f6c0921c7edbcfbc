"""Bilinear sampler and exact segment statistics against independent answers."""

import numpy as np
import pytest

from ppc_flight.terrain.sampling import (bilinear_elevation, bilinear_gradient, sample_elevation,
                                         sample_gradient, segment_excess, segment_max_and_mean)

X0, Y0, DX, DY = 1000.0, 2000.0, 30.0, 20.0


def _grid(rng, ny=7, nx=9):
    return rng.uniform(100.0, 900.0, size=(ny, nx))


def _reference_bilinear(z, e, n):
    """Independent bilinear: scipy's RegularGridInterpolator on the cell-centre axes."""
    from scipy.interpolate import RegularGridInterpolator
    ny, nx = z.shape
    f = RegularGridInterpolator((Y0 + DY * np.arange(ny), X0 + DX * np.arange(nx)), z,
                                bounds_error=False, fill_value=np.nan)
    return f(np.column_stack([n, e]))


def test_bilinear_matches_scipy_and_reproduces_nodes():
    rng = np.random.default_rng(1)
    z = _grid(rng)
    e = rng.uniform(X0, X0 + 8 * DX, 500)
    n = rng.uniform(Y0, Y0 + 6 * DY, 500)
    np.testing.assert_allclose(sample_elevation(z, X0, Y0, DX, DY, e, n), _reference_bilinear(z, e, n),
                               rtol=0, atol=1e-9)
    # row 0 is south: node (i=2, j=3) is at north = Y0 + 2 DY
    assert bilinear_elevation(z, X0, Y0, DX, DY, X0 + 3 * DX, Y0 + 2 * DY) == pytest.approx(z[2, 3])
    # the last row and column are inside (closed hull)
    assert bilinear_elevation(z, X0, Y0, DX, DY, X0 + 8 * DX, Y0 + 6 * DY) == pytest.approx(z[6, 8])


def test_outside_and_nodata_give_nan():
    z = _grid(np.random.default_rng(2))
    assert np.isnan(bilinear_elevation(z, X0, Y0, DX, DY, X0 - 1e-6, Y0 + 10.0))
    assert np.isnan(bilinear_elevation(z, X0, Y0, DX, DY, X0 + 10.0, Y0 + 6 * DY + 1e-6))
    assert np.isnan(bilinear_elevation(z, X0, Y0, DX, DY, np.nan, Y0))
    z[3, 4] = np.nan
    assert np.isnan(bilinear_elevation(z, X0, Y0, DX, DY, X0 + 4.5 * DX, Y0 + 2.5 * DY))
    assert np.isfinite(bilinear_elevation(z, X0, Y0, DX, DY, X0 + 1.5 * DX, Y0 + 0.5 * DY))


def test_gradient_of_bilinear_function_is_exact():
    # z = a + b e + c n + d e n is reproduced exactly by bilinear interpolation
    a, b, c, d = 300.0, 0.2, -0.1, 1e-4
    e_ax = X0 + DX * np.arange(9)
    n_ax = Y0 + DY * np.arange(7)
    el, nl = e_ax - X0, n_ax - Y0
    z = a + b * el[None, :] + c * nl[:, None] + d * el[None, :] * nl[:, None]
    rng = np.random.default_rng(3)
    e = rng.uniform(X0, X0 + 8 * DX, 200)
    n = rng.uniform(Y0, Y0 + 6 * DY, 200)
    g = sample_gradient(z, X0, Y0, DX, DY, e, n)
    np.testing.assert_allclose(g[:, 0], b + d * (n - Y0), atol=1e-12)
    np.testing.assert_allclose(g[:, 1], c + d * (e - X0), atol=1e-12)
    np.testing.assert_allclose(sample_elevation(z, X0, Y0, DX, DY, e, n),
                               a + b * (e - X0) + c * (n - Y0) + d * (e - X0) * (n - Y0), atol=1e-9)
    gx, gy = bilinear_gradient(z, X0, Y0, DX, DY, X0 - 1.0, Y0)
    assert np.isnan(gx) and np.isnan(gy)


@pytest.mark.parametrize("seed", range(4))
def test_segment_max_and_mean_match_dense_sampling(seed):
    rng = np.random.default_rng(10 + seed)
    z = _grid(rng)
    e0, e1 = rng.uniform(X0, X0 + 8 * DX, 2)
    n0, n1 = rng.uniform(Y0, Y0 + 6 * DY, 2)
    t = np.linspace(0.0, 1.0, 200_001)
    dense = sample_elevation(z, X0, Y0, DX, DY, e0 + t * (e1 - e0), n0 + t * (n1 - n0))
    zmax, mean = segment_max_and_mean(z, X0, Y0, DX, DY, e0, n0, e1, n1)
    assert dense.max() <= zmax + 1e-9                       # exact max is never below a sample
    assert zmax - dense.max() < 0.05                        # ... and dense sampling approaches it
    assert mean == pytest.approx(np.trapezoid(dense, t), abs=1e-6)
    h0, h1 = 400.0, 700.0
    exc_max, exc_mean = segment_excess(z, X0, Y0, DX, DY, e0, n0, e1, n1, h0, h1)
    line = h0 + t * (h1 - h0)
    assert (dense - line).max() <= exc_max + 1e-9 and exc_max - (dense - line).max() < 0.05
    assert exc_mean == pytest.approx(mean - 0.5 * (h0 + h1), abs=1e-9)


def test_segment_interior_maximum_is_found():
    # a ridge at the centre cell: the max lies strictly inside a piece, above both ends
    z = np.zeros((3, 3))
    z[1, 1] = 100.0
    zmax, _ = segment_max_and_mean(z, 0.0, 0.0, 1.0, 1.0, 0.2, 0.6, 1.8, 1.4)
    t = np.linspace(0, 1, 100_001)
    dense = sample_elevation(z, 0.0, 0.0, 1.0, 1.0, 0.2 + 1.6 * t, 0.6 + 0.8 * t)
    assert zmax == pytest.approx(dense.max(), abs=1e-6)
    z[0, 0] = np.nan
    assert np.isnan(segment_max_and_mean(z, 0.0, 0.0, 1.0, 1.0, 0.1, 0.1, 1.8, 1.4)[0])
