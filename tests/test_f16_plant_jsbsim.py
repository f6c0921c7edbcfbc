"""The JSBSim plant: trim, held flight, terrain, terminal statuses, noise, seeds, bad input."""

import math

import jsbsim
import numpy as np
import pytest

from ppc_flight.errors import ConfigError, PPCInputError
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.frames import FT_PER_M
from ppc_flight.aircraft.jsbsim_plant import (LOG_COLUMNS, F16Plant, InitialCondition, PlantConfig,
                                              Status)
from ppc_flight.aircraft.stevens_lewis import ALPHA, H, P, PE, PHI, PN, POW, Q, R, VT
from ppc_flight.terrain.dem import Terrain
from ppc_flight.terrain.jacksboro import jacksboro_terrain

jsbsim.FGJSBBase().debug_lvl = 0

FLAT = Terrain.from_array(np.full((61, 61), 200.0), dx_m=500.0)   # 30 km square, 200 m
MID = (FLAT.x0_m + 15_000.0, FLAT.y0_m + 15_000.0)
KMH_600 = 600.0 / 1.09728


def plant(aircraft="f16", terrain=FLAT, seed=0, **cfg):
    ic = InitialCondition(east_m=MID[0], north_m=MID[1], agl_m=cfg.pop("agl_m", 50.0),
                          psi_deg=cfg.pop("psi_deg", 0.0), vt_fps=KMH_600)
    return F16Plant(PlantConfig(aircraft=aircraft, **cfg), terrain, ic,
                    np.random.default_rng(seed))


@pytest.fixture(scope="module")
def jacksboro_start():
    """A Jacksboro DEM point from which 2.5 km due east rise < 20 m (room for 10 s at 50 m AGL)."""
    try:
        terrain = jacksboro_terrain()
    except Exception as e:   # the embedded DEM ships with matplotlib's sample data
        pytest.skip(f"Jacksboro DEM unavailable: {e}")
    z = terrain.elevation
    n_cells = int(2500 / terrain.dx_m)
    for i in range(z.shape[0] // 3, z.shape[0]):
        for j in range(z.shape[1] // 3, z.shape[1] - n_cells):
            row = z[i, j:j + n_cells]
            if np.all(np.isfinite(row)) and row.max() < z[i, j] + 20.0:
                return terrain, terrain.x0_m + j * terrain.dx_m, terrain.y0_m + i * terrain.dy_m
    pytest.fail("no flat-enough start found")


@pytest.mark.parametrize("aircraft", ["f16", "f16sl"])
def test_trim_over_a_dem_point_and_held_controls_stay_within_bounds(aircraft, jacksboro_start):
    terrain, east, north = jacksboro_start
    ic = InitialCondition(east_m=east, north_m=north, agl_m=50.0, psi_deg=90.0, vt_fps=KMH_600)
    p = F16Plant(PlantConfig(aircraft=aircraft, position_noise_var_ft2=0.0), terrain, ic,
                 np.random.default_rng(0))
    trim = p.trim
    assert trim.residual < 0.01
    assert 1.2 < trim.alpha_deg < 1.9          # f16 1.46, S-L 1.60-1.64 deg
    assert trim.x[VT] == pytest.approx(KMH_600, rel=1e-4)
    assert p.agl_m == pytest.approx(50.0, abs=0.5)
    x0 = p.state()
    assert p.hold(trim.u, 10.0) is Status.RUNNING
    x = p.state()
    assert p.t_s == pytest.approx(10.0, abs=1e-6)
    assert abs(x[VT] - x0[VT]) < 3.0                        # ft/s
    assert abs(x[H] - x0[H]) < 10.0                         # ft
    assert abs(math.degrees(x[PHI])) < 1.0
    assert abs(math.degrees(x[ALPHA] - x0[ALPHA])) < 0.3
    assert (x[PE] - x0[PE]) == pytest.approx(10.0 * x0[VT], rel=0.01)   # flew east


class DuckTerrain:
    """Only the documented duck-typed interface (no ``grid_args``): the plant's generic path."""

    def __init__(self, terrain):
        self.elevation_m = terrain.elevation_m
        self.lonlat_to_local = terrain.lonlat_to_local
        self.local_to_lonlat = terrain.local_to_lonlat


def test_changing_the_terrain_changes_agl_at_once():
    p = plant()
    assert p.agl_m == pytest.approx(50.0, abs=0.1)
    higher = DuckTerrain(Terrain.from_array(np.full((61, 61), 230.0), dx_m=500.0))
    p.set_terrain(higher)
    assert p.agl_m == pytest.approx(20.0, abs=0.1)
    p.step(p.trim.u)
    assert p._fdm["position/h-agl-ft"] / FT_PER_M == pytest.approx(p.agl_m, abs=0.05)
    assert p.log().column("terrain_m")[-1] == 230.0


def test_the_plant_flies_over_the_source_not_the_planners_surface():
    """One ground: the plant's terrain (JSBSim's, the AGL, ground contact) is the source DEM; the
    planner's surface (here 40 m above it in every cell) never reaches the plant."""
    lifted = Terrain(FLAT.elevation, FLAT.x0_m, FLAT.y0_m, FLAT.dx_m, FLAT.dy_m, FLAT.crs,
                     offsets=np.full((60, 60), 40.0))
    assert float(lifted.elevation_m(*MID)) == pytest.approx(240.0)
    assert float(lifted.source_elevation_m(*MID)) == pytest.approx(200.0)
    p = plant(terrain=lifted)
    assert p.agl_m == pytest.approx(50.0, abs=0.1)
    p.hold(p.trim.u, 0.5)
    assert np.allclose(p.log().column("terrain_m"), 200.0)
    assert p._fdm["position/terrain-elevation-asl-ft"] / FT_PER_M == pytest.approx(200.0)


def test_rising_terrain_ends_in_ground_contact_with_a_complete_log():
    e = FLAT.x0_m + 500.0 * np.arange(61)
    ramp = 200.0 + np.clip(e - MID[0] - 1000.0, 0.0, None) * 0.3   # 30% slope 1 km east
    terrain = Terrain.from_array(np.tile(ramp, (61, 1)), dx_m=500.0)
    p = plant(terrain=terrain, psi_deg=90.0)
    status = p.hold(p.trim.u, 20.0)
    assert status is Status.GROUND_CONTACT
    assert "ground_contact" in p.status_detail and "min_agl_m 8.0" in p.status_detail
    log = p.log()
    n = log.data.shape[0]
    assert n == 1 + round(p.t_s / p.config.dt_s)              # every step, then it stopped
    assert np.all(np.isfinite(log.data))
    assert log.column("agl_m")[-1] < 8.0 <= log.column("agl_m")[-2]
    np.testing.assert_allclose(log.column("agl_m"),
                               log.column("h_ft") / FT_PER_M - log.column("terrain_m"))
    assert p._fdm["forces/fbz-gear-lbs"] == 0.0                # no contact ever touched
    assert p.hold(p.trim.u, 1.0) is Status.GROUND_CONTACT and p.log().data.shape[0] == n


def test_full_aileron_is_a_loss_of_control_and_the_aileron_sign_is_the_books():
    for aircraft in ("f16", "f16sl"):
        p = plant(aircraft, agl_m=1000.0)
        u = p.trim.u.copy()
        u[2] = 21.5
        p.step(u)
        for _ in range(5):
            p.step(u)
        xdot = sl.derivative(p.trim.x, u)
        assert np.sign(p.state()[P]) == np.sign(xdot[P]) == -1.0
        status = p.hold(u, 5.0)
        assert status is Status.LOSS_OF_CONTROL, aircraft
        assert "phi" in p.status_detail


@pytest.mark.parametrize("channel, index", [(1, Q), (3, R)])
def test_elevator_and_rudder_signs_are_the_books(channel, index):
    for aircraft in ("f16", "f16sl"):
        p = plant(aircraft, agl_m=1000.0)
        u = p.trim.u.copy()
        u[channel] += 5.0
        for _ in range(12):
            p.step(u)
        assert np.sign(p.state()[index] - p.trim.x[index]) == np.sign(
            sl.derivative(p.trim.x, u)[index]), aircraft


def test_gps_noise_has_the_stated_variance_and_other_states_are_exact():
    p = plant(seed=11)
    x = p.state()
    obs = np.array([p.observe() for _ in range(3000)])
    err = obs - x
    for k in (PN, PE, H):
        assert abs(err[:, k].mean()) < 5 * math.sqrt(6.0 / 3000)
        assert 0.85 * 6.0 < err[:, k].var() < 1.15 * 6.0      # +-5.8 sd of the sample variance
    others = [k for k in range(13) if k not in (PN, PE, H)]
    np.testing.assert_array_equal(err[:, others], 0.0)


def test_position_perturbation_has_the_stated_variance():
    quiet, noisy = plant(seed=5, position_noise_var_ft2=0.0), plant(seed=5)
    diffs = []
    for _ in range(400):
        quiet.hold(quiet.trim.u, quiet.config.dt_s)
        noisy.hold(noisy.trim.u, noisy.config.dt_s)
        diffs.append(noisy.state()[[PN, PE, H]] - quiet.state()[[PN, PE, H]])
    steps = np.diff(np.array(diffs), axis=0)
    for k in range(3):
        assert 0.75 < steps[:, k].var() < 1.25, k             # 1 ft^2 per axis


def test_same_seed_same_flight_and_other_seed_other_flight():
    def flight(seed, **cfg):
        p = plant(seed=seed, **cfg)
        obs = [p.observe()]
        for _ in range(5):
            p.hold(p.trim.u, 0.32)
            obs.append(p.observe())
        return p.log().data, np.array(obs)

    a, oa = flight(3)
    b, ob = flight(3)
    c, oc = flight(4)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(oa, ob)
    assert not np.array_equal(a, c)
    t1, _ = flight(9, turbulence_severity=4, turbulence_wind_20ft_fps=50.0)
    t2, _ = flight(9, turbulence_severity=4, turbulence_wind_20ft_fps=50.0)
    np.testing.assert_array_equal(t1, t2)
    assert not np.array_equal(t1[:, 1:14], flight(9)[0][:, 1:14])


def test_a_steady_wind_drifts_the_ground_track_and_the_air_data_are_air_relative():
    """30 kt from the west on a northbound aircraft, started trimmed in calm air: the wind blows
    the air mass east, so the air data see it at once (sideslip from the left, airspeed up by
    the wind's 15.4 m/s in quadrature) and the ground track starts to drift east."""
    calm, windy = plant(position_noise_var_ft2=0.0), plant(position_noise_var_ft2=0.0,
                                                          wind_kts=30.0, wind_from_deg=270.0)
    wind_fps = 30.0 * 1852.0 / 3600.0 / 0.3048
    windy.hold(windy.trim.u, 1.0 / 120.0)
    assert windy.state()[VT] == pytest.approx(math.hypot(calm.state()[VT], wind_fps), rel=1e-3)
    assert windy.state()[sl.BETA] < -0.05               # the relative wind from the left
    for p in (calm, windy):
        p.hold(p.trim.u, 4.0)
    assert (windy.state()[PE] - calm.state()[PE]) / FT_PER_M > 2.0   # accelerating east


def test_turbulence_regime_follows_the_altitude_above_sea_level():
    from ppc_flight.aircraft.jsbsim_plant import turbulence_regime

    assert turbulence_regime(np.array([500.0, 900.0, 1500.0, 2500.0])) == {
        "low": 0.5, "blend": 0.25, "high": 0.25}


def test_a_property_jsbsim_lacks_is_refused():
    from ppc_flight.aircraft.jsbsim_plant import _set

    fdm = plant()._fdm
    with pytest.raises(RuntimeError, match="no property 'atmosphere/wind-nort-fps'"):
        _set(fdm, {"atmosphere/wind-north-fps"}, "atmosphere/wind-nort-fps", 1.0)


def test_holds_keep_the_control_instants_on_time():
    p = plant(position_noise_var_ft2=0.0)
    for k in range(1, 26):
        p.hold(p.trim.u, 0.32)
        assert abs(p.t_s - 0.32 * k) <= 0.5 * p.config.dt_s + 1e-9
    assert p.log().data.shape[0] == 1 + 960     # 8 s at 120 Hz
    for _ in range(7):
        p.step(p.trim.u)
    p.hold(p.trim.u, 0.32)
    assert p.log().data.shape[0] == 1 + 960 + 7 + 38


def test_log_columns_and_pow():
    p = plant(position_noise_var_ft2=0.0)
    p.hold(p.trim.u, 0.5)
    log = p.log()
    assert log.data.shape == (61, len(LOG_COLUMNS))
    np.testing.assert_allclose(np.diff(log.column("t_s")), p.config.dt_s, rtol=1e-9)
    # stock f16: pow is the book power level giving JSBSim's thrust; it reproduces the thrust
    row = log.data[-1]
    mach, h = row[LOG_COLUMNS.index("mach")], row[LOG_COLUMNS.index("h_ft")]
    thrust = sl.thrust(row[LOG_COLUMNS.index("pow")], h, mach, sl.model_vector())
    assert thrust == pytest.approx(row[LOG_COLUMNS.index("thrust_lbf")], rel=1e-9)
    assert p.state()[POW] == pytest.approx(row[LOG_COLUMNS.index("pow")], rel=1e-12)


def test_bad_input_gives_clear_messages():
    p = plant()
    with pytest.raises(PPCInputError, match=r"control elevator_deg = 30.0 is out of range: "
                                            r"allowed \[-25.0, 25.0\]"):
        p.step([0.5, 30.0, 0.0, 0.0])
    with pytest.raises(PPCInputError, match="control throttle = nan"):
        p.step([math.nan, 0.0, 0.0, 0.0])
    with pytest.raises(PPCInputError, match=r"shape \(4,\)"):
        p.step([0.5, 0.0, 0.0])
    with pytest.raises(PPCInputError, match="duration_s = -1"):
        p.hold(p.trim.u, -1.0)
    with pytest.raises(ConfigError, match="aircraft = 'f15' is not allowed: choose one of "
                                          "'f16', 'f16sl'"):
        PlantConfig(aircraft="f15")
    with pytest.raises(ConfigError, match="agl_m = -5.0 is out of range"):
        InitialCondition(agl_m=-5.0)
    with pytest.raises(ConfigError, match="vt_fps = 50.0 is out of range"):
        InitialCondition(vt_fps=50.0)
    with pytest.raises(PPCInputError, match="has no terrain elevation"):
        F16Plant(PlantConfig(), FLAT, InitialCondition(east_m=0.0, north_m=0.0),
                 np.random.default_rng(0))
    with pytest.raises(PPCInputError, match="already terminal: ground_contact"):
        plant(agl_m=5.0)
    with pytest.raises(PPCInputError, match="rng must be a numpy.random.Generator"):
        F16Plant(PlantConfig(), FLAT, InitialCondition(east_m=MID[0], north_m=MID[1]), 42)


def test_trim_failure_is_a_clear_error():
    with pytest.raises(PPCInputError, match="JSBSim could not trim aircraft 'f16sl'"):
        F16Plant(PlantConfig(aircraft="f16sl"), FLAT,
                 InitialCondition(east_m=MID[0], north_m=MID[1], agl_m=14000.0, vt_fps=200.0),
                 np.random.default_rng(0))
