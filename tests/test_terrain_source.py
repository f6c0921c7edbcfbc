"""The source DEM as the truth: SourceDem sampling, chord maxima and the conservative working grid,
against an independent bilinear sampler of the stored raster (scipy, in the source CRS)."""

import numpy as np
import pytest
import rasterio

from ppc_flight.terrain.dem import Terrain
from ppc_flight.terrain.route import terrain_for_route
from ppc_flight.terrain.sampling import segment_max_and_mean
from ppc_flight.terrain.source import SourceDem
from rasters import CASES, CASE_IDS

GEOGRAPHIC = [c for c in CASES if c.crs == "EPSG:4326"]


def _truth(case, surface, terrain, east, north):
    x, y = rasterio.warp.transform(terrain.crs, case.crs, east, north)
    return case.sample(case.grid(surface), np.asarray(x), np.asarray(y))


@pytest.fixture(scope="module", params=CASES, ids=CASE_IDS)
def spiky(request, tmp_path_factory):
    """``(case, terrain)``: the case's spikes DEM loaded for its route (max working grid)."""
    case = request.param
    path = case.write(tmp_path_factory.mktemp(case.name) / case.name, surface="spikes")
    return case, terrain_for_route(path, None, *case.route, case.corridor_m)


def _points(terrain, n, seed=0):
    rng = np.random.default_rng(seed)
    e_lo, e_hi, n_lo, n_hi = terrain.extent_m
    return rng.uniform(e_lo, e_hi, n), rng.uniform(n_lo, n_hi, n)


def test_source_elevation_is_the_source_rasters_bilinear(spiky):
    case, terrain = spiky
    e, n = _points(terrain, 20_000)
    got = terrain.source_elevation_m(e, n)
    want = _truth(case, "spikes", terrain, e, n)
    ok = np.isfinite(want)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(got[ok], want[ok], rtol=0, atol=1e-6)
    assert np.isnan(terrain.source_elevation_m(np.array([terrain.x0_m - 1e5]),
                                               np.array([terrain.y0_m]))).all()


def test_working_grid_never_below_the_source(spiky):
    """The default working grid ('max') bounds the source surface from above everywhere."""
    case, terrain = spiky
    e, n = _points(terrain, 200_000, seed=1)
    work, src = terrain.elevation_m(e, n), terrain.source_elevation_m(e, n)
    ok = np.isfinite(work) & np.isfinite(src)
    assert ok.mean() > 0.8
    assert (work[ok] - src[ok]).min() >= -1e-6


@pytest.mark.parametrize("case", GEOGRAPHIC, ids=[c.name for c in GEOGRAPHIC])
def test_bilinear_working_grid_cuts_the_spikes(tmp_path, case):
    """What the max grid is for: the old bilinear grid at the native cell cuts cell-sized relief."""
    path = case.write(tmp_path / case.name, surface="spikes")
    terrain = terrain_for_route(path, None, *case.route, case.corridor_m, resampling="bilinear")
    e, n = _points(terrain, 100_000, seed=2)
    d = terrain.elevation_m(e, n) - terrain.source_elevation_m(e, n)
    assert np.nanmin(d) < -20.0


def test_chord_max_bounds_the_source_and_is_tight(spiky):
    case, terrain = spiky
    rng = np.random.default_rng(3)
    e_lo, e_hi, n_lo, n_hi = terrain.extent_m
    e0 = rng.uniform(e_lo + 200, e_hi - 200, 300)
    n0 = rng.uniform(n_lo + 200, n_hi - 200, 300)
    ang = rng.uniform(0, 2 * np.pi, 300)
    east = np.ravel(np.column_stack([e0, e0 + 40.0 * np.cos(ang)]))
    north = np.ravel(np.column_stack([n0, n0 + 40.0 * np.sin(ang)]))
    bound = terrain.source_dem.chord_max_m(east, north)[::2]       # chords 0-1, 2-3, ...
    t = np.linspace(0.0, 1.0, 2001)
    for k in range(0, 300, 7):
        pe = east[2 * k] + t * (east[2 * k + 1] - east[2 * k])
        pn = north[2 * k] + t * (north[2 * k + 1] - north[2 * k])
        dense = _truth(case, "spikes", terrain, pe, pn)
        if not np.isfinite(dense).all():
            continue
        assert bound[k] >= dense.max() - 1e-6
        assert bound[k] <= dense.max() + 0.05                          # tight: max on a fine grid


def test_array_terrain_is_its_own_source():
    rng = np.random.default_rng(4)
    t = Terrain.from_array(rng.uniform(0, 100, (30, 40)), 50.0, 40.0)
    e, n = _points(t, 1000)
    np.testing.assert_allclose(t.source_elevation_m(e, n), t.elevation_m(e, n), rtol=0, atol=1e-8)
    assert t.source_dem.working_crs is None and t.source_dem.cell_m == pytest.approx(np.sqrt(2000.0))
    east, north = np.array([t.x0_m + 10.0, t.x0_m + 900.0]), np.array([t.y0_m + 5.0, t.y0_m + 700.0])
    src = SourceDem.from_terrain(t)
    exact = segment_max_and_mean(*t.grid_args(), east[0], north[0], east[1], north[1])[0]
    assert src.chord_max_m(east, north)[0] == pytest.approx(exact, abs=1e-8)


def test_the_bounded_surface_bounds_the_source_within_its_stated_bias(spiky):
    """The default working surface ('bounded': the source at the nodes plus one offset per cell)
    is never below the source, and its excess at any point is within its cell's bias bound."""
    case, terrain = spiky
    assert terrain.bias_bound is not None or terrain.source_dem.working_crs is None
    e, n = _points(terrain, 200_000, seed=5)
    excess = terrain.elevation_m(e, n) - _truth(case, "spikes", terrain, e, n)
    ok = np.isfinite(excess)
    assert ok.mean() > 0.8 and excess[ok].min() >= -1e-6
    if terrain.bias_bound is not None:
        j = np.clip(((e - terrain.x0_m) / terrain.dx_m).astype(int), 0, terrain.shape[1] - 2)
        i = np.clip(((n - terrain.y0_m) / terrain.dy_m).astype(int), 0, terrain.shape[0] - 2)
        bound = terrain.bias_bound[i, j]
        assert (excess[ok] <= bound[ok] + 1e-6).all()


@pytest.mark.parametrize("case", GEOGRAPHIC, ids=[c.name for c in GEOGRAPHIC])
def test_the_bounded_surface_is_far_less_biased_than_the_max_grid(tmp_path, case):
    """On a reprojected DEM with ridges, the max grid's bias is about slope x cell; the bounded
    surface's is the source's interpolation error: a small fraction of it."""
    path = case.write(tmp_path / case.name, surface="ridges")
    e = n = None
    medians = {}
    for scheme in ("bounded", "max"):
        terrain = terrain_for_route(path, None, *case.route, case.corridor_m, resampling=scheme)
        if e is None:
            e, n = _points(terrain, 50_000, seed=6)
        d = terrain.elevation_m(e, n) - terrain.source_elevation_m(e, n)
        medians[scheme] = float(np.nanmedian(d))
        assert np.nanmin(d) >= -1e-6
    assert medians["bounded"] < 0.25 * medians["max"]


def test_a_plane_needs_no_offset_and_no_refinement(tmp_path):
    """A plane in another CRS: the surface through the source at the nodes is the source up to
    the map's curvature, so the offsets are tiny and the default cell is kept."""
    case = GEOGRAPHIC[0]
    path = case.write(tmp_path / case.name, surface="plane")
    terrain = terrain_for_route(path, None, *case.route, case.corridor_m)
    native = terrain_for_route(path, None, *case.route, case.corridor_m, resampling="max").dx_m
    assert terrain.dx_m == native
    assert np.nanmax(terrain.offsets) < 0.5


def test_refinement_halves_the_cell_while_the_bias_bound_is_too_large(tmp_path, monkeypatch):
    """Cell-sized spikes: the bias bound at the default cell exceeds the targets, so the cell is
    halved, and halving stops at the size limit."""
    from ppc_flight.terrain import route

    case = GEOGRAPHIC[0]
    path = case.write(tmp_path / case.name, surface="spikes")
    default = terrain_for_route(path, None, *case.route, case.corridor_m, resampling="max")
    monkeypatch.setattr(route, "REFINE_MAX_CELLS", 4 * default.elevation.size + 1)
    refined = terrain_for_route(path, None, *case.route, case.corridor_m)
    assert refined.dx_m == pytest.approx(0.5 * default.dx_m)
    monkeypatch.setattr(route, "REFINE_MAX_CELLS", default.elevation.size)
    assert terrain_for_route(path, None, *case.route, case.corridor_m).dx_m == default.dx_m


def test_the_lattice_sampler_is_the_source_within_a_centimetre(spiky):
    case, terrain = spiky
    ny, nx = terrain.shape
    lattice = terrain.source_dem.lattice(terrain.x0_m, terrain.y0_m,
                                         terrain.x0_m + (nx - 1) * terrain.dx_m,
                                         terrain.y0_m + (ny - 1) * terrain.dy_m)
    e, n = _points(terrain, 5_000, seed=7)
    fast = np.array([lattice.elevation_m(a, b) for a, b in zip(e, n)])
    exact = terrain.source_elevation_m(e, n)
    assert np.array_equal(np.isfinite(fast), np.isfinite(exact))
    ok = np.isfinite(exact)
    assert np.abs(fast[ok] - exact[ok]).max() < 0.01
