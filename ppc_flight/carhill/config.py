"""Configuration of the car-up-the-hill experiment (paper Section 5.1).

Every ambiguity of the paper is an explicit field:

* ``model.friction``: ``"position"`` is the paper's ``v sign(z)`` read literally (friction pushes
  right in the whole valley, z < 0); ``"coulomb"`` is ``v sign(zdot)`` (opposes motion).
* ``reward.constraint``: how the planner treats the state box ``-1 <= z <= 1``, ``-2 <= zdot <= 2``:
  ``"reject"`` (log-reward -inf, paper Section 4), ``"penalty"`` (``penalty_weight`` times the
  squared excursion, per model step), ``"clamp"`` (the box is a wall) or ``"none"``.
* ``model.plant_bounds``: what the true car (and the filter's model of it) does at the box:
  ``"none"`` (the hills go on) or ``"clamp"``.
* ``reward.q`` (the diagonal of Q in (21), "e.g. the identity") and ``reward.goal``;
  ``reward.q_scale_later`` scales Q in the later horizons only (a sharper target for the short,
  warm-started re-plans, while the first horizon solves the problem DP solves).

Three configurations ship as package data in ``ppc_flight/configs/``: ``carhill_paper.toml`` (the
paper read literally), ``carhill_paper_open.toml`` (the paper's car with the state box open beyond
the hill top, Q = diag(1, 0.01) and 100 Q in the later horizons: the reading that holds the goal)
and ``carhill_hard.toml``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from ppc_flight.configs import shipped
from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.same import SameConfig
from ppc_flight.core.schedules import StepSchedule
from ppc_flight.errors import ConfigError
from ppc_flight.util.validation import load_toml, new_default, param, validate

NAMED = {"paper": "carhill_paper.toml", "paper-open": "carhill_paper_open.toml",
         "hard": "carhill_hard.toml"}
#: how the named configurations are listed in messages and help
NAMED_LIST = ", ".join(repr(n) for n in NAMED)
#: the configuration run without ``--config`` (``ppc-flight carhill``, ``run``, ``compare``): the
#: paper's car under the reading that holds the goal (50 seeds: held 50, against 1 for the literal
#: ``paper``; docs: the carhill guide)
DEFAULT_CONFIG = "paper-open"


@dataclass(frozen=True)
class CarModelConfig:
    """Dynamics (19)-(20), Euler scheme, noise and the start state."""

    friction: str = param("position", choices=("position", "coulomb"),
                          doc="'position': v sign(z) as printed; 'coulomb': v sign(zdot)")
    friction_mean: float = param(0.05, lo=0.0, doc="mean of the friction coefficient v_k")
    friction_std: float = param(0.02, lo=0.0, doc="std of v_k")
    u_max: float = param(5.0, lo=0.0, lo_open=True, doc="thrust limit |u| <= u_max [N]")
    mass_kg: float = param(1.0, lo=0.0, lo_open=True, doc="mass of the car, kg")
    g_mps2: float = param(9.81, lo=0.0, lo_open=True, doc="gravity, m/s^2")
    dt_s: float = param(0.02, lo=0.0, lo_open=True, doc="Euler step")
    control_interval_s: float = param(0.1, lo=0.0, lo_open=True,
                                      doc="sample-and-hold interval, s")
    z_bounds: tuple[float, float] = param((-1.0, 1.0), doc="state box in z [m]")
    zdot_bounds: tuple[float, float] = param((-2.0, 2.0), doc="state box in zdot [m/s]")
    plant_bounds: str = param("none", choices=("none", "clamp"),
                              doc="what the true car does at the state box")
    obs_std: tuple[float, float] = param((0.01, 0.001), lo=0.0, lo_open=True,
                                         doc="observation noise std of (z, zdot)")
    start: tuple[float, float] = param((-0.5, 0.0), doc="true initial state (z, zdot)")
    prior_std: tuple[float, float] = param((0.01, 0.001), lo=0.0, lo_open=True,
                                           doc="std of the filter's prior p(x_0) around start")

    def __post_init__(self):
        validate(self)
        for name in ("z_bounds", "zdot_bounds"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ConfigError(f"model.{name} = {(lo, hi)!r} must be increasing")
        steps = self.control_interval_s / self.dt_s
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ConfigError(f"model.control_interval_s = {self.control_interval_s} must be a "
                              f"whole multiple of dt_s = {self.dt_s}")

    @property
    def substeps(self) -> int:
        return int(round(self.control_interval_s / self.dt_s))


@dataclass(frozen=True)
class CarRewardConfig:
    """Reward (21): ``log r = -sum_j e_j' Q e_j`` over the horizon's control instants, plus the
    state-constraint treatment."""

    goal: tuple[float, float] = param((1.0, 0.0), doc="goal state (z, zdot)")
    q: tuple[float, float] = param((1.0, 1.0), lo=0.0, doc="diagonal of Q")
    constraint: str = param("reject", choices=("reject", "penalty", "clamp", "none"),
                            doc="planner's treatment of the state box")
    penalty_weight: float = param(100.0, lo=0.0, doc="'penalty': weight of squared excursion")
    box: str = param("full", choices=("full", "open_top"),
                     doc="the planner's state box: 'full' (-1 <= z <= 1, -2 <= zdot <= 2, as "
                         "printed) or 'open_top' (no position bound beyond the hill top: z >= -1 "
                         "and the velocity box only)")
    q_scale_later: float = param(1.0, lo=0.0, lo_open=True, hi=1e6,
                                 doc="factor on Q in the later (warm-started) horizons: their "
                                     "reward is (21) raised to this power, which ranks the plans "
                                     "of the deterministic problem alike and sharpens the "
                                     "stochastic target")

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class CarPlannerConfig(PlannerConfig):
    """Particle filter and SAME settings (Section 5.1.1: 20 particles, L = 50000 / 4000, rho = 1
    for 10000 / 2000 iterations then +1 every 1000 / 500, shift + append zero); ``same`` for the
    first horizon, ``same_later`` (default: the paper's sampler) for the later ones."""

    iterations_first: int = new_default(PlannerConfig, "iterations_first", 50000)
    iterations_later: int = new_default(PlannerConfig, "iterations_later", 4000)
    first_schedule: StepSchedule = new_default(
        PlannerConfig, "first_schedule",
        default_factory=lambda: StepSchedule(hold=10000, every=1000))
    later_schedule: StepSchedule = new_default(
        PlannerConfig, "later_schedule", default_factory=lambda: StepSchedule(hold=2000, every=500))
    same_later: SameConfig | None = new_default(PlannerConfig, "same_later",
                                                default_factory=lambda: SameConfig(sampler="paper"))
    u0: str = param("zeros", choices=("zeros", "constant", "push", "restarts"),
                    doc="first-horizon start u^[0]: all zero; all u0_value; all +u_max (the "
                        "saturated push); or the best of u0_restarts SAME runs at rho = 1 from "
                        "uniform random starts (scored on the nominal problem; no DP)")
    u0_value: float = param(0.0, doc="'constant': the thrust of every control (clipped to the box)")
    u0_restarts: int = param(8, lo=1, hi=1000, doc="'restarts': number of random starts")
    u0_restart_iterations: int = param(500, lo=1, hi=1_000_000,
                                       doc="'restarts': SAME iterations at rho = 1 per start")


@dataclass(frozen=True)
class CarExperimentConfig:
    """Closed-loop episode and the success definitions."""

    steps: int = param(60, lo=1, doc="control steps per episode (0.1 s each; 60 = 6 s, so that an "
                                       "entry by 4 s is followed by 2 s of tested holding)")
    goal_z_tol: float = param(0.05, lo=0.0, lo_open=True, doc="goal set |z - goal_z| <= tol")
    goal_zdot_tol: float = param(0.2, lo=0.0, lo_open=True, doc="goal set |zdot - goal_zdot| <= tol")
    stay_z_tol: float = param(0.1, lo=0.0, lo_open=True,
                              doc="after entering the goal set, success needs |z - goal_z| <= this "
                                  "at every later control instant")
    hold_s: float = param(2.0, lo=0.0, doc="success needs at least this much of the episode left "
                                          "after the entry (the holding that is tested), s")
    dp_lattice: tuple[int, int, int] = param((800, 800, 81), lo=2,
                                             doc="DP reference lattice (cells in z, cells in zdot, "
                                                 "control levels)")
    optimal_rel_tol: float = param(0.05, lo=0.0,
                                   doc="first-horizon plan counts as optimal if its deterministic "
                                       "log-reward is within this fraction of the DP optimum")

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class CarHillConfig:
    name: str = param("custom", doc="configuration name")
    model: CarModelConfig = field(default_factory=CarModelConfig)
    reward: CarRewardConfig = field(default_factory=CarRewardConfig)
    planner: CarPlannerConfig = field(default_factory=CarPlannerConfig)
    experiment: CarExperimentConfig = field(default_factory=CarExperimentConfig)

    def __post_init__(self):
        validate(self)

    def later_horizons(self) -> "CarHillConfig":
        """The configuration the later horizons plan with: ``reward.q`` scaled by
        ``reward.q_scale_later`` (``self`` where the factor is 1)."""
        r = self.reward
        if r.q_scale_later == 1.0:
            return self
        q = tuple(r.q_scale_later * w for w in r.q)
        return replace(self, reward=replace(r, q=q, q_scale_later=1.0))


def load_config(spec: str) -> CarHillConfig:
    """A name of ``NAMED`` (``"paper"``, ``"paper-open"``, ``"hard"``) or a path to a TOML file
    with the same tables."""
    if spec in NAMED:
        return load_toml(CarHillConfig, shipped(NAMED[spec]))
    if Path(spec).suffix != ".toml":
        raise ConfigError(f"{spec!r} is neither a shipped configuration nor a .toml file")
    return load_toml(CarHillConfig, Path(spec))


def with_overrides(cfg: CarHillConfig, *, steps: int | None = None, sampler: str | None = None,
                   iterations_first: int | None = None, iterations_later: int | None = None
                   ) -> CarHillConfig:
    """A copy with the command-line overrides applied (validated).  ``sampler="paper"`` selects
    Algorithms 1-3 as written for every horizon: one chain, a random walk on all controls with a
    fixed step, proposals outside the control box rejected, u* = u^[L]; ``"tempered"`` the
    tempered sampler for the first horizon."""
    exp, planner = cfg.experiment, cfg.planner
    if steps is not None:
        exp = replace(exp, steps=steps)
    if sampler == "paper":  # Algorithms 1-3 exactly as written, every horizon
        exact = dict(sampler="paper", proposal="all", step_scaling="constant", estimate="last",
                     control_box="reject")
        planner = replace(planner, same=replace(planner.same, **exact),
                          same_later=replace(planner.same_later, **exact))
    elif sampler is not None:
        planner = replace(planner, same=replace(planner.same, sampler=sampler))
    if iterations_first is not None:
        planner = replace(planner, iterations_first=iterations_first)
    if iterations_later is not None:
        planner = replace(planner, iterations_later=iterations_later)
    return replace(cfg, experiment=exp, planner=planner)
