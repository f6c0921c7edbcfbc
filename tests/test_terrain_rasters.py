"""DEM files any clone has: what the real-DEM tests check, on rasters written here and on Jacksboro.

The real-DEM tests (``test_terrain_dem.py``, ``test_terrain_reference.py``, ``needs_dems``) skip
without ``../shared/dems``; each of them has a counterpart here over the synthetic stand-ins of
:mod:`rasters` (one per real DEM: projected UTM 11N int16 / 32767, geographic uint16 / 65535,
geographic int16 / -32768, projected UTM 17S float32 / NaN; GeoTIFF, HFA and netCDF) and over the
Jacksboro DEM that ships inside matplotlib.  Expected heights come from the closed-form surface at
the point's source coordinates, found with an independent ``rasterio.warp.transform`` call.  The
clearance against the source raster (the source raster is the truth) is checked
with an independent sampler of the stored grid.
"""

import numpy as np
import pytest
import rasterio
from matplotlib import cbook
from rasterio.transform import Affine

from ppc_flight.errors import PPCInputError
from ppc_flight.terrain.dem import Terrain
from ppc_flight.terrain.jacksboro import jacksboro_geotiff
from ppc_flight.terrain.reference import ReferenceConfig, make_reference
from ppc_flight.terrain.route import terrain_for_route
from rasters import CASE_IDS, CASES, DRIVERS, pixel
from terrain_checks import JB_CELL_DEG, JB_NORTH, JB_WEST, check_properties

PROJECTED = [c for c in CASES if c.crs != "EPSG:4326"]

#: GDAL's warper places points with an approximate transformer accurate to 1/8 source pixel
TRANSFORMER_PX = 0.125
#: a stencil margin (source pixels) that covers that error
MARGIN_PX = 0.25


def _source_pixels(terrain, crs, transform):
    """Fractional source ``(row, col)`` (centres at integers) of every cell centre of ``terrain``."""
    ee, nn = np.meshgrid(terrain.east_axis_m, terrain.north_axis_m)
    x, y = rasterio.warp.transform(terrain.crs, crs, ee.ravel(), nn.ravel())
    x, y = np.reshape(x, ee.shape), np.reshape(y, ee.shape)
    return (*pixel(transform, x, y), x, y)


def _check_footprint(terrain, row, col, shape):
    """Cells off the source raster are NaN; returns where the bilinear stencil lies inside it."""
    ny, nx = shape
    m = MARGIN_PX
    inside = (row >= m) & (row <= ny - 1 - m) & (col >= m) & (col <= nx - 1 - m)
    outside = (row < -0.5 - m) | (row > ny - 0.5 + m) | (col < -0.5 - m) | (col > nx - 0.5 + m)
    assert inside.mean() > 0.8
    assert np.isnan(terrain.elevation[outside]).all()
    return inside


@pytest.mark.parametrize("driver", DRIVERS)
@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_synthetic_dems_load_with_nodata_as_nan(tmp_path, case, driver):
    """Mirrors test_real_dems_load_with_nodata_as_nan: the UTM zone of the area, nodata -> NaN
    where the source has it, the plane's heights elsewhere, values within the data range."""
    ny, nx = case.shape
    r0, r1, c0, c1 = hole = (ny // 2 - 3, ny // 2 + 3, nx // 3 - 3, nx // 3 + 3)
    path = case.write(tmp_path / case.name, hole=hole, driver=driver)
    t = Terrain.from_file(path)
    assert t.crs.to_epsg() == case.utm_epsg
    row, col, x, y = _source_pixels(t, case.crs, case.transform)
    inside = _check_footprint(t, row, col, case.shape)
    m = MARGIN_PX
    touches = (row > r0 - 1 - m) & (row < r1 + m) & (col > c0 - 1 - m) & (col < c1 + m)
    in_hole = (row >= r0 + m) & (row <= r1 - 1 - m) & (col >= c0 + m) & (col <= c1 - 1 - m)
    assert in_hole.sum() >= 9 and np.isnan(t.elevation[in_hole]).all()
    clear = inside & ~touches
    tol = TRANSFORMER_PX * (abs(case.slope[0]) + abs(case.slope[1])) + 1e-6
    np.testing.assert_allclose(t.elevation[clear], case.plane(x, y)[clear], rtol=0, atol=tol)
    src = case.grid(hole=hole).astype(float)
    valid = src[src != case.nodata] if not np.isnan(case.nodata) else src[np.isfinite(src)]
    z = t.elevation[np.isfinite(t.elevation)]
    assert valid.min() - 1e-6 <= z.min() and z.max() <= valid.max() + 1e-6


def test_jacksboro_loads_like_a_real_dem(tmp_path, monkeypatch):
    """Mirrors test_real_dems_load_with_nodata_as_nan on the embedded DEM (no nodata: NaN only off
    its rotated footprint), whole file at its native cell size, converted afresh from matplotlib."""
    monkeypatch.setenv("PPC_FLIGHT_TERRAIN_CACHE", str(tmp_path))
    t = Terrain.from_file(jacksboro_geotiff())
    assert t.crs.to_epsg() == 32616
    z_src = cbook.get_sample_data("jacksboro_fault_dem.npz")["elevation"]
    transform = Affine(JB_CELL_DEG, 0.0, JB_WEST, 0.0, -JB_CELL_DEG, JB_NORTH)   # SOURCES.md
    row, col, _, _ = _source_pixels(t, "EPSG:4326", transform)
    inside = _check_footprint(t, row, col, z_src.shape)
    assert np.isfinite(t.elevation[inside]).all()
    z = t.elevation[np.isfinite(t.elevation)]
    assert z_src.min() <= z.min() and z.max() <= z_src.max()
    assert (z_src.min(), z_src.max()) == (236.0, 1076.0)          # SOURCES.md


@pytest.mark.parametrize("driver", DRIVERS)
@pytest.mark.parametrize("case", PROJECTED, ids=[c.name for c in PROJECTED])
def test_same_crs_synthetic_dem_keeps_source_cells_exactly(tmp_path, case, driver):
    """Mirrors test_same_crs_dem_keeps_source_cells_exactly: a DEM already in the local UTM zone
    at its own cell size is copied, not resampled (noise would not survive resampling), NaN on its
    nodata cells; a window of it (what terrain_for_route loads) is the same cells' slice."""
    ny, nx = case.shape
    hole = (10, 14, 20, 25)
    path = case.write(tmp_path / case.name, surface="noise", hole=hole, driver=driver)
    src = case.grid("noise", hole).astype(float)
    src[hole[0]:hole[1], hole[2]:hole[3]] = np.nan
    t = Terrain.from_file(path)
    # netCDF keeps coordinates, not the transform: cell centres are off by ~1e-9 cells there
    np.testing.assert_allclose(t.elevation, src[::-1], rtol=0, atol=1e-6)   # row 0 south
    west, north = case.transform.c, case.transform.f
    assert (t.x0_m, t.y0_m) == pytest.approx((west + 0.5 * case.cell, north - (ny - 0.5) * case.cell),
                                             abs=1e-6)
    assert t.dx_m == pytest.approx(case.cell, rel=1e-9)
    xs, ys = case.centres()
    rows, cols = np.array([1, 11, ny // 2, ny - 2]), np.array([1, 22, nx // 3, nx - 2])
    np.testing.assert_allclose(t.elevation_m(xs[rows, cols], ys[rows, cols]), src[rows, cols],
                               atol=1e-9)
    # a window of columns 5-59 and rows 3-39 (bounds 1 m inside those cells' outer edges)
    c = case.cell
    bounds = (west + 5 * c + 1.0, north - 40 * c + 1.0, west + 60 * c - 1.0, north - 3 * c - 1.0)
    w = Terrain.from_file(path, local_crs=case.crs, bounds_local=bounds, resolution_m=case.cell)
    np.testing.assert_allclose(w.elevation, src[3:40, 5:60][::-1], rtol=0, atol=1e-6)
    beside = (bounds[0] + nx * c, bounds[1], bounds[2] + nx * c, bounds[3])     # east of the DEM
    assert np.isnan(Terrain.from_file(path, local_crs=case.crs, bounds_local=beside).elevation).all()


def _route_terrain(case, path, config):
    return terrain_for_route(path, None, *case.route, config.corridor_m)


@pytest.fixture(scope="module", params=CASES, ids=CASE_IDS)
def reference_run(request, tmp_path_factory):
    """``(case, terrain, config, ref, info)``: a reference over the case's ridges, its own format."""
    case = request.param
    config = ReferenceConfig(corridor_m=case.corridor_m)
    path = case.write(tmp_path_factory.mktemp(case.name) / case.name, surface="ridges")
    terrain = _route_terrain(case, path, config)
    return (case, terrain, config, *make_reference(terrain, *case.route, config))


def test_synthetic_dems_give_valid_references(reference_run):
    """Mirrors test_real_dems_give_valid_references, over ridges with saddles off the line."""
    case, terrain, config, ref, info = reference_run
    assert terrain.crs.to_epsg() == case.utm_epsg
    check_properties(terrain, *case.route, config, ref, info)
    assert info.dp_cost_m < info.straight_cost_m               # the saddles were worth a detour


def test_reference_keeps_clearance_over_the_source_raster(reference_run):
    """AGL >= clearance against the source raster sampled in its own CRS (independent bilinear,
    scipy on the stored grid) at every node and densely between them, for every case: before the
    source became the truth, geographic DEMs' references passed 42.7 m (geo_uint16) and 45.4 m
    (geo_int16) above it, the bilinear working grid having cut the ridges' crests."""
    case, terrain, config, ref, info = reference_run
    x, y = rasterio.warp.transform(terrain.crs, case.crs, ref.east_m, ref.north_m)
    truth = case.sample(case.grid("ridges"), np.asarray(x), np.asarray(y))
    np.testing.assert_allclose(ref.terrain_m, truth, rtol=0, atol=1e-6)
    assert (ref.alt_m - truth).min() >= config.clearance_m - 1e-9
    dense = ref.resample(0.002)
    x, y = rasterio.warp.transform(terrain.crs, case.crs, dense.east_m, dense.north_m)
    agl = dense.alt_m - case.sample(case.grid("ridges"), np.asarray(x), np.asarray(y))
    assert agl.min() >= config.clearance_m - 1e-6


GEOGRAPHIC = [c for c in CASES if c.crs == "EPSG:4326"]


@pytest.mark.parametrize("case", GEOGRAPHIC, ids=[c.name for c in GEOGRAPHIC])
def test_sharp_relief_keeps_clearance_over_the_source_raster(tmp_path, case):
    """Cell-sized spikes and ridges on a geographic DEM (the worst case for resampling): AGL >=
    clearance against the source raster (independent scipy bilinear in lon/lat) at every node and
    densely between them.  Before the source became the truth this failed by tens of metres
    (the reference kept its 50 m above a working grid that had cut the spikes)."""
    config = ReferenceConfig(corridor_m=case.corridor_m)
    path = case.write(tmp_path / case.name, surface="spikes")
    terrain = _route_terrain(case, path, config)
    ref, info = make_reference(terrain, *case.route, config)
    z = case.grid("spikes")
    dense = ref.resample(0.002)
    for r in (ref, dense):
        x, y = rasterio.warp.transform(terrain.crs, case.crs, r.east_m, r.north_m)
        agl = r.alt_m - case.sample(z, np.asarray(x), np.asarray(y))
        assert agl.min() >= config.clearance_m - 1e-6, agl.min()
    assert info.min_agl_m >= config.clearance_m - 1e-9


@pytest.mark.parametrize("where, message", [
    ("middle", r"has no data \(nodata, or outside the DEM\) inside the corridor near lat"),
    ("end", r"end \(lat .*\) is on nodata of the DEM"),
])
@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_corridor_on_nodata_is_refused(tmp_path, case, where, message):
    """Nodata (the file's own value) on the route's line or under its end: a PPCInputError naming
    the problem, never a reference through unknown terrain."""
    (lat_a, lon_a), (lat_b, lon_b) = case.route
    lat, lon = ((0.5 * (lat_a + lat_b), 0.5 * (lon_a + lon_b)) if where == "middle"
                else (lat_b, lon_b))
    path = case.write(tmp_path / case.name, surface="ridges", hole=case.hole_at(lat, lon))
    config = ReferenceConfig(corridor_m=case.corridor_m)
    terrain = _route_terrain(case, path, config)
    with pytest.raises(PPCInputError, match=message):
        make_reference(terrain, *case.route, config)
