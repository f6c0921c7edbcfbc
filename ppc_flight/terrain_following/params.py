"""The numbers the terrain-following kernels read, in one :class:`TFParams` (paper Section 5.2.1).

Numba-compatible named tuples of scalars and arrays: the rollout settings with the actuators and
the Stevens-Lewis model vector (:class:`RolloutParams`), the reward's scales and limits
(:class:`RewardParams`, :mod:`ppc_flight.terrain_following.config`), the DEM grid the planner
scores clearance on (:class:`DemGrid`) and the reference (:class:`Reference`), built by
:func:`pack_params`.  They travel to a pool worker in a pickle, so every problem with other
settings shares one compiled kernel.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.actuators import ActuatorConfig
from ppc_flight.terrain_following.config import TFConfig


class Actuators(NamedTuple):
    """The first-order rate-limited actuators (:class:`ActuatorConfig`), each ``(4,)`` in the order
    of ``u``: time constants ``tau_s`` s, ``rate`` limits per s, position limits ``lo``, ``hi``."""

    tau_s: np.ndarray
    rate: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


class RolloutParams(NamedTuple):
    """The planner's model: RK4 step ``dt_s`` s, ``steps`` per control interval, and from
    interval ``far_from`` on ``far_dt_s`` s and ``far_steps`` (module docstring; the same as
    ``dt_s`` and ``steps`` when the option is off), ``structure`` (replicates = 'structure'),
    ``frozen_atmosphere``, ``reuse_prefix`` (the memo's prefix reuse, module docstring),
    ``g_fps2``, the Stevens-Lewis ``model`` vector ``(sl.MODEL_SIZE,)`` and the ``actuators``
    (the mismatch parameters are in the state)."""

    dt_s: float
    steps: int
    far_from: int
    far_dt_s: float
    far_steps: int
    structure: bool
    frozen_atmosphere: bool
    reuse_prefix: bool
    g_fps2: float
    model: np.ndarray
    actuators: Actuators


class RewardParams(NamedTuple):
    """The penalty scales and limits of :class:`~ppc_flight.terrain_following.config` ``reward``
    (angles converted to rad): deviation scales m, below-reference allowance and scale m, load
    factor limits and scale g, attitude limits and scale rad, ground clearance and scale m, the
    off-DEM penalty."""

    horizontal_scale_m: float
    vertical_scale_m: float
    below_ref_limit_m: float
    below_ref_scale_m: float
    nz_max: float
    nz_min: float
    nz_scale: float
    max_bank_rad: float
    max_pitch_rad: float
    alpha_min_rad: float
    alpha_max_rad: float
    max_sideslip_rad: float
    attitude_scale_rad: float
    min_clearance_m: float
    clearance_scale_m: float
    off_dem_penalty: float


class DemGrid(NamedTuple):
    """The planner's terrain surface as :func:`~ppc_flight.terrain.sampling.surface_elevation`
    reads it: ``z_m`` ``(rows, cols)`` node elevations m (NaN nodata), ``offset_m`` ``(rows - 1,
    cols - 1)`` the cells' offsets m, grid origin ``x0_m``, ``y0_m`` and cell sizes ``dx_m``,
    ``dy_m`` in the terrain CRS (``Terrain.surface_args()``)."""

    z_m: np.ndarray
    offset_m: np.ndarray
    x0_m: float
    y0_m: float
    dx_m: float
    dy_m: float


class Reference(NamedTuple):
    """The reference every ``dt_s`` seconds from its start: ``east_m``, ``north_m``, ``alt_m``
    ``(n,)`` in the terrain CRS (held at the last point beyond the end)."""

    dt_s: float
    east_m: np.ndarray
    north_m: np.ndarray
    alt_m: np.ndarray


class TFParams(NamedTuple):
    """Everything the terrain-following kernels read (:func:`pack_params`); ``origin_*_m`` is the
    frame origin in the terrain CRS (``pn = (north - origin_north_m) / M_PER_FT``)."""

    rollout: RolloutParams
    reward: RewardParams
    terrain: DemGrid
    reference: Reference
    origin_east_m: float
    origin_north_m: float


def pack_params(config: TFConfig, terrain, ref_east_m: np.ndarray, ref_north_m: np.ndarray,
                ref_alt_m: np.ndarray, ref_dt_s: float, origin_east_m: float,
                origin_north_m: float, actuators: ActuatorConfig, aircraft: str) -> TFParams:
    """The kernels' :class:`TFParams`.  ``ref_*`` ``(n,)`` are the reference every ``ref_dt_s``
    seconds from its start (metres in the terrain CRS); ``origin_*`` the frame origin."""
    m, r = config.model, config.reward
    z, offsets, x0, y0, dx, dy = terrain.surface_args()
    ref = Reference(float(ref_dt_s), *(np.array(a, dtype=np.float64)
                                       for a in (ref_east_m, ref_north_m, ref_alt_m)))
    if not ref.east_m.ndim == 1 or not ref.east_m.shape == ref.north_m.shape == ref.alt_m.shape \
            or ref.east_m.size < 2:
        raise ValueError("ref_east_m, ref_north_m, ref_alt_m must be (n,) arrays of one size n >= 2")
    rad = math.radians
    return TFParams(
        rollout=RolloutParams(
            dt_s=float(m.dt_s), steps=int(m.steps_per_control),
            far_from=int(m.far_from) if m.far_dt_s > 0.0 else int(config.planner.horizon),
            far_dt_s=float(m.far_dt_s) if m.far_dt_s > 0.0 else float(m.dt_s),
            far_steps=int(m.far_steps_per_control),
            structure=m.replicates == "structure", frozen_atmosphere=m.atmosphere == "frozen",
            reuse_prefix=bool(m.reuse_prefix), g_fps2=float(sl.G_FPS2),
            model=np.array(sl.model_vector(xcg=m.xcg)),
            actuators=Actuators(actuators.tau_s_array(), actuators.rate_array(),
                                actuators.lo_array(), actuators.hi_array())),
        reward=RewardParams(*(float(value) for value in (
            r.horizontal_scale_m, r.vertical_scale_m, r.below_ref_limit_m, r.below_ref_scale_m,
            r.nz_max, r.nz_min, r.nz_scale, rad(r.max_bank_deg), rad(r.max_pitch_deg),
            rad(r.alpha_min_deg), rad(r.alpha_max_deg), rad(r.max_sideslip_deg),
            rad(r.attitude_scale_deg), r.min_clearance_m, r.clearance_scale_m,
            r.off_dem_penalty))),
        terrain=DemGrid(np.ascontiguousarray(z, dtype=np.float64),
                        np.ascontiguousarray(offsets, dtype=np.float64), float(x0), float(y0),
                        float(dx), float(dy)),
        reference=ref, origin_east_m=float(origin_east_m), origin_north_m=float(origin_north_m))
