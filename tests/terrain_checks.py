"""Shared by the terrain tests: where the real DEMs are, and the properties every reference has."""

from pathlib import Path

import numpy as np
import pytest

#: real DEMs (SOURCES.md there), outside the repository: the tests that read them skip elsewhere
DEMS = Path(__file__).resolve().parents[1].parent / "shared" / "dems"
needs_dems = pytest.mark.skipif(not DEMS.is_dir(), reason=f"real DEMs folder {DEMS} is absent")

# the Jacksboro DEM's outer edges (deg), documented in ../shared/dems/SOURCES.md; 3" cells
JB_WEST, JB_EAST, JB_NORTH, JB_SOUTH = -84.41375, -84.07791667, 36.73291667, 36.44625
JB_CELL_DEG = 1.0 / 1200.0


def check_properties(terrain, start, end, config, ref, info):
    """Every reference: ends at A and B, in the corridor, turn rate, AGL on the source DEM, climb
    and load-factor limits, cost."""
    assert (ref.lat_deg[0], ref.lon_deg[0]) == pytest.approx(start, abs=1e-7)
    assert (ref.lat_deg[-1], ref.lon_deg[-1]) == pytest.approx(end, abs=1e-7)
    a = np.array(terrain.lonlat_to_local(start[1], start[0]), dtype=float)
    b = np.array(terrain.lonlat_to_local(end[1], end[0]), dtype=float)
    u = (b - a) / np.linalg.norm(b - a)
    rel = np.column_stack([ref.east_m, ref.north_m]) - a
    assert np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0]).max() <= config.corridor_m + 1e-6
    along = rel @ u
    assert along.min() >= -1e-6 and along.max() <= np.linalg.norm(b - a) + 1e-6
    # turn rate, measured on a fine resampling, and the track's curvature radius at the nodes
    fine = ref.resample(0.02)
    rate = np.degrees(np.abs(np.diff(fine.heading_rad)) / np.diff(fine.t_s))
    assert rate.max() <= config.turn_rate_deg_s * (1 + 1e-9)
    p = np.column_stack([ref.east_m, ref.north_m])
    x, y, w = p[:-2], p[1:-1], p[2:]
    cross = np.abs((y - x)[:, 0] * (w - x)[:, 1] - (y - x)[:, 1] * (w - x)[:, 0])
    sides = np.linalg.norm(y - x, axis=1) * np.linalg.norm(w - y, axis=1) * np.linalg.norm(w - x, axis=1)
    radius = sides[cross > 1e-9] / (2 * cross[cross > 1e-9])
    assert radius.min() >= config.turn_radius_m * (1 - 1e-6)
    # ground clearance against the SOURCE DEM (the truth) at every node and on a very fine
    # resampling between them, and the bounds the summary reports (source and working grid)
    at_nodes = ref.alt_m - terrain.source_elevation_m(ref.east_m, ref.north_m)
    assert at_nodes.min() >= config.clearance_m - 1e-9
    np.testing.assert_allclose(ref.terrain_m, ref.alt_m - at_nodes, atol=1e-9)
    dense = ref.resample(0.002)
    agl = dense.alt_m - terrain.source_elevation_m(dense.east_m, dense.north_m)
    assert agl.min() >= config.clearance_m - 1e-6
    assert info.min_agl_m >= config.clearance_m - 1e-9
    assert info.min_agl_m <= agl.min() + 1e-9
    agl_working = dense.alt_m - terrain.elevation_m(dense.east_m, dense.north_m)
    assert info.min_agl_working_m <= np.nanmin(agl_working) + 1e-9
    check_vertical_limits(ref, config)
    assert info.dp_cost_m <= info.straight_cost_m + 1e-9
    assert np.all(np.diff(ref.t_s) > 0) and ref.t_s[-1] == pytest.approx(ref.s_m[-1] / config.speed_mps)


def check_vertical_limits(ref, config):
    """Climb/dive angles and the commanded load factor, recomputed from the reference's own
    ``alt_m`` and ``s_m``: the rounded profile's a'' = (m_i - m_{i-1}) / mid-chord distance, its
    vertical acceleration V^2 a'' / g within [max_push_g, max_pull_g] at every interior node, and
    n = cos(gamma)(1 + V^2 a''/g) - 1 within the limits for every angle up to the steepest limit."""
    ds = np.diff(ref.s_m)
    slope = np.diff(ref.alt_m) / ds
    climb = np.degrees(np.arctan(slope))
    assert climb.max() <= config.max_climb_deg + 1e-9 and -climb.min() <= config.max_dive_deg + 1e-9
    h = 0.5 * (ds[1:] + ds[:-1])
    accel_g = (ref.speed_mps ** 2 / 9.80665) * np.diff(slope) / h
    assert accel_g.max() <= config.max_pull_g * (1 + 1e-9)
    assert accel_g.min() >= config.max_push_g * (1 + 1e-9)
    steepest = np.radians(max(config.max_climb_deg, config.max_dive_deg))
    for gamma in np.linspace(0.0, steepest, 5):
        n_minus_1 = np.cos(gamma) * (1.0 + accel_g) - 1.0
        assert n_minus_1.max() <= config.max_pull_g + 1e-9
        assert n_minus_1.min() >= config.max_push_g - 1e-9
    # the recorded load factor: cos of the rounded curve's angle at the node times (1 + accel)
    node_slope = slope[:-1] + np.diff(slope) * ds[:-1] / (ds[:-1] + ds[1:])
    n = np.cos(np.arctan(node_slope)) * (1.0 + accel_g)
    np.testing.assert_allclose(ref.load_factor_g[1:-1], n, atol=1e-9)
    np.testing.assert_allclose(ref.load_factor_g[[0, -1]], np.cos(np.arctan(slope[[0, -1]])), atol=1e-9)
    assert ref.load_factor_g.max() - 1.0 <= config.max_pull_g + 1e-9
    assert ref.load_factor_g.min() - 1.0 >= config.max_push_g - 1e-9
