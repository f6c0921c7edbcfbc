"""Local frame: lat/lon round trips, meridian convergence, and the plant's own position report."""

import math

import jsbsim
import numpy as np
import pytest

from ppc_flight.errors import PPCInputError
from ppc_flight.aircraft.frames import FT_PER_M, LocalFrame
from ppc_flight.aircraft.jsbsim_plant import F16Plant, InitialCondition, PlantConfig
from ppc_flight.aircraft.stevens_lewis import H, PE, PN, PSI
from ppc_flight.terrain.dem import Terrain

jsbsim.FGJSBBase().debug_lvl = 0

# 300 km east of the central meridian of UTM 16N at 36 N: convergence about 1.9 deg
TERRAIN = Terrain.from_array(np.full((101, 101), 200.0), dx_m=400.0, x0_m=780_000.0,
                             y0_m=3_980_000.0, crs="EPSG:32616")
CENTRE = (800_000.0, 4_000_000.0)


def test_round_trip_local_lonlat_local_below_0_1_m():
    frame = LocalFrame(TERRAIN, *CENTRE, radius_m=20_000.0)
    rng = np.random.default_rng(3)
    e = CENTRE[0] + rng.uniform(-20_000, 20_000, 200)
    n = CENTRE[1] + rng.uniform(-20_000, 20_000, 200)
    lon, lat = frame.to_lonlat(n * FT_PER_M, e * FT_PER_M)
    e2, n2, _ = frame.lonlat_to_en_conv(lat, lon)
    assert np.max(np.hypot(e2 - e, n2 - n)) < 0.1
    for k in range(5):   # the plant's scalar path gives the same numbers
        pn, pe, _ = frame.navigation(float(lat[k]), float(lon[k]))
        assert abs(pn / FT_PER_M - n[k]) < 0.1 and abs(pe / FT_PER_M - e[k]) < 0.1
    assert frame.fit_error_m < 0.01


def test_convergence_matches_the_transverse_mercator_formula():
    frame = LocalFrame(TERRAIN, *CENTRE, radius_m=20_000.0)
    lon, lat = frame.to_lonlat(CENTRE[1] * FT_PER_M, CENTRE[0] * FT_PER_M)
    _, _, conv = frame.lonlat_to_en_conv(lat, lon)
    # gamma = atan(tan(lon - lon0) sin(lat)) (spherical TM); grid azimuth of true north = -gamma
    gamma = math.atan(math.tan(math.radians(lon[0] + 87.0)) * math.sin(math.radians(lat[0])))
    assert conv[0] == pytest.approx(-gamma, abs=2e-4)
    assert abs(conv[0]) > math.radians(1.5)


def test_origin_offset_and_bad_frame_input():
    frame = LocalFrame(TERRAIN, *CENTRE, origin_east_m=CENTRE[0], origin_north_m=CENTRE[1])
    lon, lat = frame.to_lonlat(1000.0 * FT_PER_M, -500.0 * FT_PER_M)
    pn, pe, _ = frame.navigation(float(lat[0]), float(lon[0]))
    assert pn / FT_PER_M == pytest.approx(1000.0, abs=0.01)
    assert pe / FT_PER_M == pytest.approx(-500.0, abs=0.01)
    with pytest.raises(PPCInputError, match="radius_m = 500.0 is out of range"):
        LocalFrame(TERRAIN, *CENTRE, radius_m=500.0)
    with pytest.raises(PPCInputError, match="centre_east_m = nan must be finite"):
        LocalFrame(TERRAIN, math.nan, CENTRE[1])


def test_plant_reports_its_start_in_grid_coordinates_and_grid_heading():
    ic = InitialCondition(east_m=CENTRE[0] + 1234.5, north_m=CENTRE[1] - 678.9, agl_m=100.0,
                          psi_deg=30.0)
    plant = F16Plant(PlantConfig(), TERRAIN, ic, np.random.default_rng(0))
    x = plant.trim.x
    # the trimmed start is one JSBSim step (the engine-settle step) after the initial condition
    step_m = ic.vt_fps / FT_PER_M * plant.config.dt_s
    assert x[PN] / FT_PER_M == pytest.approx(ic.north_m + step_m * math.cos(math.radians(30.0)),
                                             abs=0.1)
    assert x[PE] / FT_PER_M == pytest.approx(ic.east_m + step_m * math.sin(math.radians(30.0)),
                                             abs=0.1)
    assert math.degrees(x[PSI]) == pytest.approx(30.0, abs=0.01)
    # JSBSim's true heading differs by the convergence (~1.9 deg here)
    true_psi = plant._fdm["attitude/psi-deg"]
    assert abs(true_psi - 30.0) > 1.5
    assert plant.agl_m == pytest.approx(100.0, abs=0.05)


def test_start_by_lonlat_and_by_altitude():
    lon, lat = TERRAIN.local_to_lonlat(np.array([CENTRE[0]]), np.array([CENTRE[1]]))
    ic = InitialCondition.at_lonlat(TERRAIN, float(lon[0]), float(lat[0]), alt_m=500.0)
    assert ic.east_m == pytest.approx(CENTRE[0], abs=1e-6)
    assert ic.north_m == pytest.approx(CENTRE[1], abs=1e-6)
    plant = F16Plant(PlantConfig(), TERRAIN, ic, np.random.default_rng(0))
    assert plant.trim.x[H] / FT_PER_M == pytest.approx(500.0, abs=0.05)
    assert plant.agl_m == pytest.approx(300.0, abs=0.05)          # terrain at 200 m
    with pytest.raises(PPCInputError, match="alt_m = 150.0 is not above the terrain"):
        F16Plant(PlantConfig(), TERRAIN, InitialCondition(east_m=CENTRE[0], north_m=CENTRE[1],
                                                          alt_m=150.0), np.random.default_rng(0))
    with pytest.raises(PPCInputError, match=r"alt_m = 20000.0 is out of range"):
        InitialCondition(alt_m=20000.0)
