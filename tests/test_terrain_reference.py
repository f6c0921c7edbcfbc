"""Reference trajectories: properties, metamorphic relations, real DEMs, resampling."""

import math

import numpy as np
import pytest

from ppc_flight.errors import PPCInputError
from ppc_flight.terrain.dem import Terrain
from ppc_flight.terrain.jacksboro import DEFAULT_ROUTE
from ppc_flight.terrain.reference import ReferenceConfig, make_reference
from ppc_flight.terrain.route import terrain_for_route
from ppc_flight.terrain.synthetic import synthetic_terrain
from terrain_checks import DEMS, check_properties, needs_dems


def _ridges(offset=0.0, ny=101):
    """Synthetic ridge terrain 16 x 10 km at 100 m (odd ny: the middle row is a grid row)."""
    t = synthetic_terrain(np.random.default_rng(np.random.SeedSequence(42)), size_m=(16_000.0, 10_000.0),
                          resolution_m=100.0, ridge_spacing_m=2500.0)
    return Terrain.from_array(t.elevation[:ny] + offset, 100.0, x0_m=t.x0_m, y0_m=t.y0_m, crs=t.crs)


def _route(terrain, west_m=2000.0, east_m=14000.0):
    """(lat, lon) of two points on the terrain's middle row."""
    mid = terrain.y0_m + 0.5 * (terrain.shape[0] - 1) * terrain.dy_m
    lon, lat = terrain.local_to_lonlat([terrain.x0_m + west_m, terrain.x0_m + east_m], [mid, mid])
    return (float(lat[0]), float(lon[0])), (float(lat[1]), float(lon[1]))


@pytest.fixture(scope="module")
def ridges():
    t = _ridges()
    start, end = _route(t)
    config = ReferenceConfig(corridor_m=1500.0, stage_m=600.0)
    ref, info = make_reference(t, start, end, config)
    return t, start, end, config, ref, info


def test_properties_on_ridge_terrain(ridges):
    check_properties(*ridges)
    t, start, end, config, ref, info = ridges
    assert np.abs(info.lateral_index).max() > 0                # it does leave the line here


def test_flat_terrain_gives_straight_line_at_clearance():
    flat = Terrain.from_array(np.full((81, 161), 321.0), 100.0)
    start, end = _route(flat)
    config = ReferenceConfig(corridor_m=1500.0, clearance_m=50.0)
    ref, info = make_reference(flat, start, end, config)
    assert np.all(info.lateral_index == 0)
    assert info.max_lateral_dev_m < 1e-6
    np.testing.assert_allclose(ref.alt_m, 371.0, atol=1e-9)
    assert ref.length_m == pytest.approx(12_000.0, abs=1e-3)


def test_constant_offset_shifts_profile_and_keeps_track(ridges):
    t, start, end, config, ref, info = ridges
    t2 = Terrain.from_array(t.elevation + 123.25, t.dx_m, x0_m=t.x0_m, y0_m=t.y0_m, crs=t.crs)
    ref2, info2 = make_reference(t2, start, end, config)
    np.testing.assert_array_equal(info2.lateral_index, info.lateral_index)
    np.testing.assert_allclose(ref2.east_m, ref.east_m, atol=1e-9)
    np.testing.assert_allclose(ref2.north_m, ref.north_m, atol=1e-9)
    np.testing.assert_allclose(ref2.alt_m, ref.alt_m + 123.25, atol=1e-6)


def test_mirrored_terrain_gives_mirrored_path(ridges):
    t, start, end, config, ref, info = ridges
    mirrored = Terrain.from_array(t.elevation[::-1], t.dx_m, x0_m=t.x0_m, y0_m=t.y0_m, crs=t.crs)
    ref2, info2 = make_reference(mirrored, start, end, config)
    np.testing.assert_array_equal(info2.lateral_index, -info.lateral_index)
    mid = t.y0_m + 0.5 * (t.shape[0] - 1) * t.dy_m
    np.testing.assert_allclose(ref2.north_m - mid, -(ref.north_m - mid), atol=1e-6)
    np.testing.assert_allclose(ref2.alt_m, ref.alt_m, atol=1e-6)


def test_wider_corridor_and_looser_turn_limit_never_cost_more(ridges):
    t, start, end, config, ref, info = ridges
    narrow = make_reference(t, start, end, ReferenceConfig(corridor_m=800.0, stage_m=600.0))[1]
    looser = make_reference(t, start, end, ReferenceConfig(corridor_m=1500.0, stage_m=600.0,
                                                           turn_rate_deg_s=20.0))[1]
    tighter = make_reference(t, start, end, ReferenceConfig(corridor_m=1500.0, stage_m=600.0,
                                                            turn_rate_deg_s=5.0))[1]
    assert info.dp_cost_m <= narrow.dp_cost_m + 1e-6
    assert looser.dp_cost_m <= info.dp_cost_m + 1e-6 <= tighter.dp_cost_m + 2e-6
    assert looser.dp_cost_m < tighter.dp_cost_m                 # the limit matters on this terrain


def test_jacksboro_default_route_follows_valleys():
    config = ReferenceConfig()
    terrain = terrain_for_route("jacksboro", None, *DEFAULT_ROUTE, config.corridor_m)
    ref, info = make_reference(terrain, *DEFAULT_ROUTE, config)
    check_properties(terrain, *DEFAULT_ROUTE, config, ref, info)
    assert 28_000.0 < info.grid.length_m < 32_000.0
    mean_alt = np.trapezoid(ref.alt_m, ref.s_m) / ref.length_m
    straight = np.trapezoid(info.straight.alt_m, info.straight.s_m) / info.straight.length_m
    assert mean_alt < straight - 50.0


@needs_dems
@pytest.mark.parametrize("name, start, end, corridor_m", [
    ("topotoolbox_srtm_bigtujunga30m_utm11.tif", (34.32, -118.31), (34.32, -117.99), 2000.0),
    ("geocompy_srtm.tif", (37.19, -113.046), (37.46, -113.046), 2000.0),
    ("pysheds_dem.tif", (32.56, -97.33), (32.78, -97.33), 2000.0),
    ("geocompy_dem.tif", (-9.648, -78.2993), (-9.626, -78.2993), 500.0),
])
@pytest.mark.slow
def test_real_dems_give_valid_references(name, start, end, corridor_m):
    config = ReferenceConfig(corridor_m=corridor_m)
    terrain = terrain_for_route(DEMS / name, None, start, end, corridor_m)
    ref, info = make_reference(terrain, start, end, config)
    check_properties(terrain, start, end, config, ref, info)


def test_resampling_at_control_interval(ridges):
    ref = ridges[4]
    r = ref.resample(0.32)
    assert r.t_s[1] == pytest.approx(0.32) and r.t_s[-1] == pytest.approx(ref.duration_s)
    assert np.all(np.diff(r.t_s[:-1]) == pytest.approx(0.32))
    same = ref.at_times(ref.t_s)
    for name in ("east_m", "north_m", "alt_m", "heading_rad", "gamma_rad", "s_m"):
        np.testing.assert_allclose(getattr(same, name), getattr(ref, name), atol=1e-9)
    np.testing.assert_allclose(same.lat_deg, ref.lat_deg, atol=1e-10)
    # midpoints interpolate linearly between nodes
    tm = 0.5 * (ref.t_s[:-1] + ref.t_s[1:])
    mid = ref.at_times(tm)
    np.testing.assert_allclose(mid.alt_m, 0.5 * (ref.alt_m[:-1] + ref.alt_m[1:]), atol=1e-9)
    np.testing.assert_allclose(mid.gamma_rad, ref.gamma_rad[:-1])
    with pytest.raises(PPCInputError, match="times must be"):
        ref.at_times([ref.duration_s + 1.0])
    assert math.isclose(ref.speed_mps, 600 / 3.6)


def test_endpoint_errors(ridges):
    t, start, end, config = ridges[:4]
    with pytest.raises(PPCInputError, match="start .* is outside the DEM"):
        make_reference(t, (start[0], start[1] - 1.0), end, config)
    hole = t.elevation.copy()
    j_end = int(round((t.lonlat_to_local(end[1], end[0])[0] - t.x0_m) / t.dx_m))
    hole[:, j_end - 1: j_end + 2] = np.nan
    holed = Terrain.from_array(hole, t.dx_m, x0_m=t.x0_m, y0_m=t.y0_m, crs=t.crs)
    with pytest.raises(PPCInputError, match="end .* is on nodata"):
        make_reference(holed, start, end, config)
