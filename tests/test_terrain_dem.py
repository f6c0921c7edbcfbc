"""DEM input: Jacksboro georeferencing, lat/lon round trip, real DEMs, file errors."""

from pathlib import Path

import numpy as np
import pytest
import rasterio

from ppc_flight.errors import PPCInputError
from ppc_flight.terrain.dem import Terrain, north_up_transform, utm_crs
from ppc_flight.terrain.jacksboro import jacksboro_arrays, jacksboro_geotiff, jacksboro_terrain
from terrain_checks import DEMS, JB_EAST, JB_NORTH, JB_SOUTH, JB_WEST, needs_dems


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty terrain cache, so that the Jacksboro conversion really runs."""
    monkeypatch.setenv("PPC_FLIGHT_TERRAIN_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_jacksboro_geotiff_has_documented_corners_and_north_row_first(fresh_cache):
    path = jacksboro_geotiff()
    assert path.parent == fresh_cache
    with rasterio.open(path) as src:
        assert src.crs.to_epsg() == 4326
        assert src.shape == (344, 403)
        left, bottom, right, top = src.bounds
        assert (left, right, top, bottom) == pytest.approx((JB_WEST, JB_EAST, JB_NORTH, JB_SOUTH),
                                                           abs=1e-6)
        z = src.read(1)
    raw = np.load(Path(__import__("matplotlib").get_data_path()) / "sample_data"
                  / "jacksboro_fault_dem.npz")
    np.testing.assert_array_equal(z, raw["elevation"])          # row 0 (north) kept first
    assert float(raw["ymin"]) > float(raw["ymax"])               # the swapped keys of SOURCES.md


def _lonlat_bilinear(z_north_first, lon, lat, north_first=True):
    """Independent bilinear on the geographic grid (scipy), cell centres from the documented edges."""
    from scipy.interpolate import RegularGridInterpolator
    ny, nx = z_north_first.shape
    d = 1.0 / 1200.0
    lats = JB_NORTH - d * (np.arange(ny) + 0.5)
    z = z_north_first if north_first else z_north_first[::-1]
    f = RegularGridInterpolator((lats[::-1], JB_WEST + d * (np.arange(nx) + 0.5)), z[::-1])
    return f(np.column_stack([lat, lon]))


def test_jacksboro_terrain_puts_north_row_north(fresh_cache):
    terrain = jacksboro_terrain(resolution_m=30.0)
    assert terrain.crs.to_epsg() == 32616
    rng = np.random.default_rng(0)
    lon = rng.uniform(JB_WEST + 0.01, JB_EAST - 0.01, 400)
    lat = rng.uniform(JB_SOUTH + 0.01, JB_NORTH - 0.01, 400)
    got = terrain.elevation_m(*terrain.lonlat_to_local(lon, lat))
    z, _ = jacksboro_arrays()
    right = np.abs(got - _lonlat_bilinear(z, lon, lat)).mean()
    flipped = np.abs(got - _lonlat_bilinear(z, lon, lat, north_first=False)).mean()
    assert right < 15.0 and flipped > 5 * right
    # valid cells span the documented footprint (to within one 3" cell)
    ee, nn = np.meshgrid(terrain.east_axis_m, terrain.north_axis_m)
    ok = np.isfinite(terrain.elevation)
    vlon, vlat = terrain.local_to_lonlat(ee[ok], nn[ok])
    assert vlon.min() == pytest.approx(JB_WEST, abs=1e-3) and vlon.max() == pytest.approx(JB_EAST, abs=1e-3)
    assert vlat.min() == pytest.approx(JB_SOUTH, abs=1e-3) and vlat.max() == pytest.approx(JB_NORTH, abs=1e-3)


def test_lonlat_round_trip_below_a_decimetre():
    terrain = jacksboro_terrain()
    rng = np.random.default_rng(1)
    e = rng.uniform(*terrain.extent_m[:2], 1000)
    n = rng.uniform(*terrain.extent_m[2:], 1000)
    lon, lat = terrain.local_to_lonlat(e, n)
    e2, n2 = terrain.lonlat_to_local(lon, lat)
    assert np.hypot(e2 - e, n2 - n).max() < 0.1
    assert utm_crs(-84.2, 36.5).to_epsg() == 32616 and utm_crs(-78.3, -9.6).to_epsg() == 32717
    # grid convergence, against the textbook approximation (lon - lon0) sin(lat) (UTM 16N: lon0 = -87)
    gamma = terrain.grid_convergence_rad(e[:50], n[:50])
    np.testing.assert_allclose(np.degrees(gamma), (lon[:50] + 87.0) * np.sin(np.radians(lat[:50])),
                               atol=0.01)


def test_geotiff_round_trip_is_exact_and_keeps_row_order(tmp_path):
    z = np.arange(12.0).reshape(3, 4) * 10.0           # row 0 south
    z[1, 2] = np.nan
    t = Terrain.from_array(z, 50.0, x0_m=600_025.0, y0_m=4_100_025.0, crs="EPSG:32616")
    back = Terrain.from_file(t.to_geotiff(tmp_path / "t.tif"))
    np.testing.assert_array_equal(back.elevation, z)
    assert (back.x0_m, back.y0_m, back.dx_m, back.crs) == (t.x0_m, t.y0_m, 50.0, t.crs)
    assert back.elevation_m(t.x0_m + 75.0, t.y0_m) == pytest.approx(15.0)
    ge, gn = back.gradient(t.x0_m + 25.0, t.y0_m + 10.0)
    assert (float(ge), float(gn)) == pytest.approx((10.0 / 50.0, 40.0 / 50.0))


@needs_dems
@pytest.mark.parametrize("name, epsg, lo, hi", [
    ("topotoolbox_srtm_bigtujunga30m_utm11.tif", 32611, 315.0, 2295.0),
    ("geocompy_srtm.tif", 32612, 1024.0, 2892.0),
    ("pysheds_dem.tif", 32614, 147.0, 298.0),
    ("geocompy_dem.tif", 32717, 238.0, 1094.0),
])
def test_real_dems_load_with_nodata_as_nan(name, epsg, lo, hi):
    t = Terrain.from_file(DEMS / name)
    assert t.crs.to_epsg() == epsg
    z = t.elevation[np.isfinite(t.elevation)]
    assert z.size > 0.8 * t.elevation.size
    assert lo - 25.0 <= z.min() and z.max() <= hi + 25.0      # bilinear stays within the data range


@needs_dems
def test_same_crs_dem_keeps_source_cells_exactly():
    path = DEMS / "topotoolbox_srtm_bigtujunga30m_utm11.tif"
    t = Terrain.from_file(path)
    with rasterio.open(path) as src:
        z = src.read(1).astype(float)
        rows, cols = np.array([5, 300, 600]), np.array([7, 500, 1100])
        xs, ys = rasterio.transform.xy(src.transform, rows, cols)
    np.testing.assert_allclose(t.elevation_m(np.array(xs), np.array(ys)), z[rows, cols], atol=1e-9)


def test_missing_corrupt_and_crs_less_files(tmp_path):
    with pytest.raises(PPCInputError, match="DEM file not found"):
        Terrain.from_file(tmp_path / "nope.tif")
    bad = tmp_path / "bad.tif"
    bad.write_bytes(b"II*\x00 this is not a tiff" * 10)
    with pytest.raises(PPCInputError, match="not a raster that GDAL can read"):
        Terrain.from_file(bad)
    nocrs = tmp_path / "nocrs.tif"
    with rasterio.open(nocrs, "w", driver="GTiff", width=20, height=20, count=1, dtype="float32",
                       transform=north_up_transform(-84.3, 36.6, 1 / 1200, 1 / 1200)) as dst:
        dst.write(np.full((1, 20, 20), 300.0, dtype=np.float32))
    with pytest.raises(PPCInputError, match="has no CRS"):
        Terrain.from_file(nocrs)
    t = Terrain.from_file(nocrs, crs="EPSG:4326")
    assert t.crs.to_epsg() == 32616 and np.nanmax(t.elevation) == pytest.approx(300.0)
    with pytest.raises(PPCInputError, match="not a valid CRS"):
        Terrain.from_file(nocrs, crs="EPSG:999999")
