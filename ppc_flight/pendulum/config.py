"""The pendulum's configuration: validated frozen dataclasses, loaded from the shipped
``pendulum.toml`` (``"swingup"``) or a TOML file with the same tables."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ppc_flight.configs import shipped
from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.same import SameConfig
from ppc_flight.util.validation import Validated, load_toml, new_default, param

#: the shipped configurations by name
NAMED = {"swingup": "pendulum.toml"}


@dataclass(frozen=True)
class PendulumModelConfig(Validated):
    """Gym's pendulum (SI units, angle from upright) and the noise of the plant and the filter."""

    dt_s: float = param(0.05, lo=0.0, lo_open=True, hi=1.0, doc="step = control interval, s")
    gravity_mps2: float = param(10.0, lo=0.0, lo_open=True, doc="gravity, m/s^2")
    mass_kg: float = param(1.0, lo=0.0, lo_open=True, doc="mass of the bob, kg")
    length_m: float = param(1.0, lo=0.0, lo_open=True, doc="length of the rod, m")
    max_speed_radps: float = param(8.0, lo=0.0, lo_open=True, doc="the rate is clipped to this")
    max_torque_nm: float = param(2.0, lo=0.0, lo_open=True, doc="control box |u| <= this")
    start: tuple[float, float] = param((math.pi, 0.0), doc="true initial (angle rad, rate rad/s)")
    prior_std: tuple[float, float] = param((0.01, 0.01), lo=0.0, lo_open=True,
                                           doc="std of the filter's prior around start")
    process_std: tuple[float, float] = param((0.002, 0.01), lo=0.0,
                                             doc="std of the noise added to (angle, rate) per step")
    obs_std: tuple[float, float] = param((0.01, 0.05), lo=0.0, lo_open=True,
                                         doc="observation noise std of (angle, rate)")


@dataclass(frozen=True)
class PendulumRewardConfig(Validated):
    """Gym's cost ``wrap(th)^2 + rate_weight thd^2 + torque_weight u^2`` per step, times
    ``scale`` in the log-reward (SAME's inverse temperature)."""

    rate_weight: float = param(0.1, lo=0.0, doc="cost weight of the squared rate")
    torque_weight: float = param(0.001, lo=0.0, doc="cost weight of the squared torque")
    scale: float = param(50.0, lo=0.0, lo_open=True, hi=1e6, doc="log r = -scale x cost")


@dataclass(frozen=True)
class PendulumPlannerConfig(PlannerConfig):
    """The filter and SAME of the swing-up (the shipped values; how they were chosen:
    ``pendulum.toml``): the shared defaults' iterations, schedules and 1 s horizon, 200
    particles and the paper's sampler with mixed moves in the later horizons."""

    particles: int = new_default(PlannerConfig, "particles", 200)
    same_later: SameConfig | None = new_default(
        PlannerConfig, "same_later", default_factory=lambda: SameConfig(sampler="paper",
                                                                      proposal="mixed"))


@dataclass(frozen=True)
class PendulumEpisodeConfig(Validated):
    """The closed-loop episode and its success test (:func:`~ppc_flight.pendulum.problem.
    swing_up`)."""

    steps: int = param(160, lo=1, doc="control steps (160 x 0.05 s = 8 s)")
    enter_angle_rad: float = param(0.1, lo=0.0, lo_open=True, doc="upright: |angle| <= this ...")
    enter_rate_radps: float = param(0.5, lo=0.0, lo_open=True, doc="... and |rate| <= this")
    hold_angle_rad: float = param(0.2, lo=0.0, lo_open=True,
                                  doc="success: |angle| <= this from then on ...")
    min_hold_s: float = param(2.0, lo=0.0, doc="... with at least this much of the episode left")


@dataclass(frozen=True)
class PendulumConfig(Validated):
    name: str = param("swingup", doc="configuration name")
    model: PendulumModelConfig = field(default_factory=PendulumModelConfig)
    reward: PendulumRewardConfig = field(default_factory=PendulumRewardConfig)
    planner: PendulumPlannerConfig = field(default_factory=PendulumPlannerConfig)
    episode: PendulumEpisodeConfig = field(default_factory=PendulumEpisodeConfig)


def load_config(name: str | None = None) -> PendulumConfig:
    """A shipped configuration (``NAMED``; None: ``"swingup"``) or a TOML file."""
    name = "swingup" if name is None else name
    return load_toml(PendulumConfig, shipped(NAMED[name]) if name in NAMED else Path(name))
