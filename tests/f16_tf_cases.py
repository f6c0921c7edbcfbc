"""Shared small cases for the F-16 terrain-following tests (not collected by pytest)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.trim import trim_level
from ppc_flight.aircraft.actuators import ActuatorConfig
from ppc_flight.terrain_following.config import TFConfig, load_config
from ppc_flight.terrain_following.params import pack_params
from ppc_flight.terrain_following.problem import TerrainFollowingProblem
from ppc_flight.terrain_following.state import mismatch_prior_mean, planner_state
from ppc_flight.terrain.dem import Terrain
from ppc_flight.terrain.reference import ReferenceConfig, make_reference

GROUND_M = 100.0
DX_M = 200.0
VT_FPS = 600.0 / 3.6 / 0.3048


def flat_terrain(n: int = 161) -> Terrain:
    """32 km x 32 km flat terrain at GROUND_M."""
    return Terrain.from_array(np.full((n, n), GROUND_M), dx_m=DX_M)


def hill_terrain(n: int = 161) -> Terrain:
    """Flat terrain with a smooth 60 m hill across the middle (east-west ridge)."""
    north = np.arange(n) * DX_M
    z = GROUND_M + 60.0 * np.exp(-0.5 * ((north - 0.5 * n * DX_M) / 1500.0) ** 2)
    return Terrain.from_array(np.repeat(z[:, None], n, axis=1), dx_m=DX_M)


def route(terrain: Terrain, km: float = 20.0):
    """A south-to-north reference over ``terrain`` (make_reference, 50 m clearance)."""
    e = terrain.x0_m + 0.5 * (terrain.shape[1] - 1) * DX_M
    n0 = terrain.y0_m + 4000.0
    lon, lat = terrain.local_to_lonlat(np.array([e, e]), np.array([n0, n0 + km * 1000.0]))
    ref, _ = make_reference(terrain, (float(lat[0]), float(lon[0])), (float(lat[1]), float(lon[1])),
                            ReferenceConfig(corridor_m=1000.0))
    return ref


def small_config(first: int = 200, later: int = 100, estimate_mismatch: bool = True,
                 **model) -> TFConfig:
    cfg = load_config()
    return replace(cfg, model=replace(cfg.model, **model),
                   mismatch=replace(cfg.mismatch, estimate=estimate_mismatch),
                   planner=replace(cfg.planner, iterations_first=first, iterations_later=later,
                                   first_schedule=replace(cfg.planner.first_schedule, every=50),
                                   later_schedule=replace(cfg.planner.later_schedule, every=25)))


def straight_problem(cfg: TFConfig, terrain: Terrain, alt_m: float = GROUND_M + 100.0,
                     aircraft: str = "f16sl"):
    """A problem whose reference flies north from the frame origin at VT_FPS, altitude ``alt_m``;
    returns ``(problem, x0 (NX_TF,) trimmed on the reference at t = 0)``."""
    e0 = terrain.x0_m + 16000.0
    n0 = terrain.y0_m + 4000.0
    t = np.arange(400) * cfg.model.control_interval_s
    ref_n = n0 + VT_FPS * 0.3048 * t
    params = pack_params(cfg, terrain, np.full(t.size, e0), ref_n, np.full(t.size, alt_m),
                         cfg.model.control_interval_s, e0, n0, ActuatorConfig(), aircraft)
    trim = trim_level(VT_FPS, alt_m / 0.3048)
    x_sl = trim.x.copy()
    x_sl[sl.PN] = x_sl[sl.PE] = 0.0
    x = planner_state(x_sl, trim.u[sl.ELEVATOR:], 0.0, mismatch_prior_mean(cfg, aircraft),
                      np.zeros(3))
    return TerrainFollowingProblem(cfg, params), x, trim.u
