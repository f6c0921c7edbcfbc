"""The pendulum's configuration: validated frozen dataclasses (``param``: default, range, doc),
loaded from the shipped ``pendulum.toml`` (``"swingup"``, which sets the planner: 200 particles,
the paper's sampler with mixed moves in the later horizons) or a TOML file with its tables."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ppc_flight.configs import shipped
from ppc_flight.core.config import PlannerConfig
from ppc_flight.util.validation import Validated, load_toml, param

POSITIVE = dict(lo=0.0, lo_open=True)


@dataclass(frozen=True)
class PendulumModelConfig(Validated):
    """Gym's pendulum (SI units, angle from upright) and the noise of the plant and the filter."""

    dt_s: float = param(0.05, hi=1.0, doc="step = control interval, s", **POSITIVE)
    gravity_mps2: float = param(10.0, doc="gravity, m/s^2", **POSITIVE)
    mass_kg: float = param(1.0, doc="mass of the bob, kg", **POSITIVE)
    length_m: float = param(1.0, doc="length of the rod, m", **POSITIVE)
    max_speed_radps: float = param(8.0, doc="the rate is clipped to this", **POSITIVE)
    max_torque_nm: float = param(2.0, doc="control box |u| <= this", **POSITIVE)
    start: tuple[float, float] = param((math.pi, 0.0), doc="true initial (angle rad, rate rad/s)")
    prior_std: tuple[float, float] = param((0.01, 0.01), doc="std of the filter's prior around "
                                           "start", **POSITIVE)
    process_std: tuple[float, float] = param((0.002, 0.01), lo=0.0,
                                             doc="std of the noise added to (angle, rate) per step")
    obs_std: tuple[float, float] = param((0.01, 0.05), doc="observation noise std of (angle, "
                                         "rate)", **POSITIVE)


@dataclass(frozen=True)
class PendulumRewardConfig(Validated):
    """Gym's cost ``wrap(th)^2 + rate_weight thd^2 + torque_weight u^2`` per step, times
    ``scale`` in the log-reward (SAME's inverse temperature)."""

    rate_weight: float = param(0.1, lo=0.0, doc="cost weight of the squared rate")
    torque_weight: float = param(0.001, lo=0.0, doc="cost weight of the squared torque")
    scale: float = param(50.0, hi=1e6, doc="log r = -scale x cost", **POSITIVE)


@dataclass(frozen=True)
class PendulumEpisodeConfig(Validated):
    """The closed-loop episode and its success test (:func:`~ppc_flight.pendulum.problem.
    swing_up`)."""

    steps: int = param(160, lo=1, doc="control steps (160 x 0.05 s = 8 s)")
    enter_angle_rad: float = param(0.1, doc="upright: |angle| <= this ...", **POSITIVE)
    enter_rate_radps: float = param(0.5, doc="... and |rate| <= this", **POSITIVE)
    hold_angle_rad: float = param(0.2, doc="success: |angle| <= this from then on ...", **POSITIVE)
    min_hold_s: float = param(2.0, lo=0.0, doc="... with at least this much of the episode left")


@dataclass(frozen=True)
class PendulumConfig(Validated):
    name: str = param("swingup", doc="configuration name")
    model: PendulumModelConfig = field(default_factory=PendulumModelConfig)
    reward: PendulumRewardConfig = field(default_factory=PendulumRewardConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    episode: PendulumEpisodeConfig = field(default_factory=PendulumEpisodeConfig)


def load_config(name: str | None = None) -> PendulumConfig:
    """The shipped ``"swingup"`` (also for None: ``pendulum.toml``) or a TOML file."""
    return load_toml(PendulumConfig, shipped("pendulum.toml") if name in (None, "swingup")
                     else Path(name))
