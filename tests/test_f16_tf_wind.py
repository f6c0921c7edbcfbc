"""The steady wind: the rollouts move with it, its Kalman filter is the exact posterior of its
linear-Gaussian model, and in a closed loop against the JSBSim plant the estimate finds the
plant's wind; the weather's configuration and the plant it makes."""

import math
from dataclasses import replace

import numpy as np
import pytest

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.jsbsim_plant import wind_ned_fps
from ppc_flight.errors import ConfigError
from ppc_flight.terrain_following.config import (TFDisturbanceConfig, TFWindEstimateConfig,
                                                 TURBULENCE_LEVELS)
from ppc_flight.terrain_following.flight import fly, plant_config
from ppc_flight.terrain_following.state import NAV, WIND
from ppc_flight.terrain_following.wind import WindKalman, wind_moments
from f16_tf_cases import flat_terrain, route, small_config, straight_problem

KT = 1852.0 / 3600.0 / 0.3048       # ft/s per kt


def test_the_rollout_moves_with_the_wind():
    """With the atmosphere frozen (else the vertical wind's altitude changes the air density a
    little) the wind adds ``T w`` to the positions and changes nothing else."""
    cfg = small_config(atmosphere="frozen")
    problem, x0, u = straight_problem(cfg, flat_terrain())
    wind = np.array([30.0, -45.0, 6.0])
    rows = np.tile(x0, (2, 1))
    rows[1, WIND] = wind
    out = problem.predict(rows, u, per_row=True)
    expected = cfg.model.control_interval_s * wind * np.array([1.0, 1.0, -1.0])
    np.testing.assert_allclose(out[1, NAV] - out[0, NAV], expected, atol=1e-9)
    others = np.setdiff1d(np.arange(out.shape[1]), np.concatenate([NAV, WIND]))
    np.testing.assert_array_equal(out[1, others], out[0, others])
    np.testing.assert_array_equal(out[1, WIND], wind)        # carried on


def test_the_wind_filter_is_the_exact_posterior_of_its_linear_model():
    """With no random walk and no position kick the model is a Bayesian linear regression of
    each axis' GPS positions on (start position, wind): the filter's wind must be its posterior."""
    t, gps, n = 0.32, 6.0, 25
    config = TFWindEstimateConfig(estimate=True, prior_sd_fps=20.0, prior_sd_down_fps=4.0,
                                  walk_sd_fps=0.0)
    kalman = WindKalman(config, t, 0.0, gps)
    rng = np.random.default_rng(5)
    wind_true, pos0 = np.array([25.0, -14.0, 2.0]), np.array([100.0, -50.0, 3000.0])
    steps = rng.normal(0.0, 50.0, (n, 3))                     # the model's air displacements
    sign = np.array([1.0, 1.0, -1.0])
    truth = pos0 + np.cumsum(steps, axis=0) + t * np.arange(1, n + 1)[:, None] * wind_true * sign
    y0 = pos0 + rng.normal(0.0, math.sqrt(gps), 3)
    ys = truth + rng.normal(0.0, math.sqrt(gps), (n, 3))
    mean, cov = kalman.initial(y0)
    for k in range(n):
        mean, cov = kalman.update(mean, cov, steps[k], ys[k])
    est, sd = wind_moments(mean, cov)
    prior_sd = np.array([20.0, 20.0, 4.0])
    for axis in range(3):
        x = np.column_stack([np.ones(n), t * np.arange(1, n + 1) * sign[axis]])
        target = ys[:, axis] - np.cumsum(steps[:, axis])
        # prior: start position ~ N(y0, gps) (the filter's), wind ~ N(0, prior_sd^2)
        prior_precision = np.diag([1.0 / gps, 1.0 / prior_sd[axis] ** 2])
        precision = x.T @ x / gps + prior_precision
        post_cov = np.linalg.inv(precision)
        post_mean = post_cov @ (x.T @ target / gps + prior_precision @ [y0[axis], 0.0])
        assert est[axis] == pytest.approx(post_mean[1], abs=1e-8)
        assert sd[axis] == pytest.approx(math.sqrt(post_cov[1, 1]), rel=1e-8)


def test_the_wind_filter_with_a_random_walk_is_the_exact_posterior():
    """With the wind's random walk (as wide as the one that follows turbulence's gusts) and the
    position kick on, the filter's last wind must be the exact Gaussian conditional of the whole
    linear model written out as one joint Gaussian of independent standard normals."""
    t, gps, kick, walk, n = 0.32, 6.0, 1.0, 5.0, 20
    config = TFWindEstimateConfig(estimate=True, prior_sd_fps=20.0, prior_sd_down_fps=4.0,
                                  walk_sd_fps=walk)
    kalman = WindKalman(config, t, kick, gps)
    rng = np.random.default_rng(11)
    steps = rng.normal(0.0, 50.0, (n, 3))
    y0 = np.array([100.0, -50.0, 3000.0])
    ys = y0 + np.cumsum(steps, axis=0) + rng.normal(0.0, 15.0, (n, 3))
    mean, cov = kalman.initial(y0)
    for k in range(n):
        mean, cov = kalman.update(mean, cov, steps[k], ys[k])
    est, sd = wind_moments(mean, cov)
    sign, prior_sd = np.array([1.0, 1.0, -1.0]), np.array([20.0, 20.0, 4.0])
    for axis in range(3):
        # z = (p0, w0, kicks 1..n, walks 1..n, gps errors 1..n), all N(0, 1)
        size = 2 + 3 * n
        pos, wind = np.zeros(size), np.zeros(size)
        pos[0], wind[1] = math.sqrt(gps), prior_sd[axis]
        pos_mean, obs_rows, obs_mean = y0[axis], [], []
        for k in range(n):
            pos = pos + t * sign[axis] * wind
            pos[2 + k] = math.sqrt(kick)
            pos_mean += steps[k, axis]
            wind = wind.copy()
            wind[2 + n + k] = walk
            row = pos.copy()
            row[2 + 2 * n + k] = math.sqrt(gps)
            obs_rows.append(row)
            obs_mean.append(pos_mean)
        a = np.array(obs_rows)
        gain = np.linalg.solve(a @ a.T, a @ wind)
        post_mean = gain @ (ys[:, axis] - np.array(obs_mean))
        post_var = wind @ wind - (a @ wind) @ gain
        assert est[axis] == pytest.approx(post_mean, abs=1e-8)
        assert sd[axis] == pytest.approx(math.sqrt(post_var), rel=1e-8)


def test_the_disturbance_levels_make_the_plant_config():
    assert plant_config(small_config()).turbulence_severity == 0
    for name, (severity, wind_20ft) in TURBULENCE_LEVELS.items():
        fields = TFDisturbanceConfig(turbulence=name).plant_fields()
        assert (fields["turbulence_severity"], fields["turbulence_wind_20ft_fps"]) == (
            severity, wind_20ft)
    custom = TFDisturbanceConfig(turbulence="custom", turbulence_severity=5,
                                 turbulence_wind_20ft_fps=60.0, wind_kts=12.0, wind_from_deg=90.0)
    cfg = replace(small_config(), disturbance=custom)
    plant = plant_config(cfg, "f16sl")
    assert (plant.aircraft, plant.turbulence_severity, plant.turbulence_wind_20ft_fps,
            plant.wind_kts, plant.wind_from_deg) == ("f16sl", 5, 60.0, 12.0, 90.0)
    with pytest.raises(ConfigError, match="turbulence"):
        TFDisturbanceConfig(turbulence="gusty")


def test_a_closed_loop_in_a_crosswind_estimates_the_plants_wind():
    """4 s (12 control steps) in 30 kt from the west on a northbound route, the wind estimated:
    the estimate is the plant's wind (rotated into the grid frame) within 3 kt per component."""
    terrain = flat_terrain()
    ref = route(terrain)
    cfg = small_config(200, 100)
    cfg = replace(cfg, flight=replace(cfg.flight, duration_s=4.0),
                  wind_estimate=replace(cfg.wind_estimate, estimate=True),
                  disturbance=replace(cfg.disturbance, wind_kts=30.0, wind_from_deg=270.0))
    flight = fly(cfg, terrain, ref, plant_config(cfg, "f16sl"), seed=2, progress=False)
    s = flight.summary()
    assert s["status"] == "ok"
    truth = np.array(s["disturbance"]["wind_grid_fps"])
    north, east = wind_ned_fps(30.0, 270.0)
    assert math.hypot(*truth[:2]) == pytest.approx(math.hypot(north, east), rel=1e-12)
    est = np.array([s["wind_final"][n]["mean"] for n in ("wind_north_fps", "wind_east_fps",
                                                          "wind_down_fps")])
    np.testing.assert_allclose(est, truth, atol=3.0 * KT)
    # the plant's log has the same wind at every step (no turbulence)
    np.testing.assert_allclose(flight.column("wind_east_fps")[-1], truth[1], rtol=1e-6)
    assert s["disturbance"]["turbulence_regime"] is None


def test_the_weather_options_set_the_configuration():
    import argparse

    from ppc_flight.commands import fly as fly_cli

    parser = argparse.ArgumentParser()
    fly_cli.add_arguments(parser)
    args = parser.parse_args(["--turbulence-severity", "5", "--turbulence-wind-fps", "40",
                              "--wind-kts", "30", "--wind-from-deg", "62", "--estimate-wind",
                              "--set", "planner.iterations_later=123"])
    cfg = fly_cli._config(args)
    assert cfg.disturbance == TFDisturbanceConfig(turbulence="custom", turbulence_severity=5,
                                                  turbulence_wind_20ft_fps=40.0, wind_kts=30.0,
                                                  wind_from_deg=62.0)
    assert cfg.wind_estimate.estimate and cfg.planner.iterations_later == 123
    plant = plant_config(cfg)
    assert (plant.turbulence_severity, plant.turbulence_wind_20ft_fps) == (5, 40.0)
    calm = fly_cli._config(parser.parse_args([]))
    assert calm == fly_cli._config(parser.parse_args(["--turbulence", "none"]))
    assert plant_config(calm) == plant_config(small_config())
