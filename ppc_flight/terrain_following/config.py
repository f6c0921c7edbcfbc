"""Configuration of F-16 terrain following with PPC (paper Section 5.2.1).

Every weight and limit of the horizon reward is a named field.  The log-reward of one replicate
is a sum over the control instants ``i = 1..N`` of the horizon (times ``t_k + 0.32 i``)::

    log r = - sum_i [ (d_h,i / horizontal_scale_m)^2 + (d_v,i / vertical_scale_m)^2
                      + hinge(ref_alt_i - alt_i, below_ref_limit_m, below_ref_scale_m)
                      + hinge(nz_i, nz_max) + hinge(-nz_i, -nz_min)            (scale nz_scale)
                      + hinge(|phi_i|, max_bank_deg) + hinge(|theta_i|, max_pitch_deg)
                      + hinge(alpha_i, alpha_max_deg) + hinge(-alpha_i, -alpha_min_deg)
                      + hinge(|beta_i|, max_sideslip_deg)
                      + hinge(min_clearance_m - agl_i, 0, clearance_scale_m)
                      + off_dem_penalty [if the point is outside the DEM] ]

    hinge(g, limit, scale) = (max(0, g - limit) / scale)^2

``d_h`` is the horizontal distance and ``d_v`` the altitude difference (m) from the reference point
of the *same time*; ``agl`` is the height above the DEM (bilinear).  Each hinge is zero where its
constraint holds and grows quadratically in the violation, measured in units of its scale: the
penalty functions of paper Section 4 ("discourage it using a penalty function which sharply reduces
the probability density").  The sideslip hinge is not in the paper's list: it keeps the random-walk
rudder from flying uncoordinated.

The shipped defaults are the values in ``ppc_flight/configs/f16_paper.toml``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ppc_flight.configs import shipped
from ppc_flight.core.config import PlannerConfig
from ppc_flight.core.same import SameConfig
from ppc_flight.core.schedules import StepSchedule
from ppc_flight.errors import ConfigError
from ppc_flight.util.validation import load_toml, new_default, param, validate

DEFAULT_CONFIG = "f16_paper.toml"


@dataclass(frozen=True)
class TFRewardConfig:
    """Weights and limits of the horizon log-reward (module docstring)."""

    horizontal_scale_m: float = param(6.0, lo=0.0, lo_open=True,
                                      doc="horizontal deviation per unit of log-reward, m")
    vertical_scale_m: float = param(3.0, lo=0.0, lo_open=True,
                                    doc="vertical deviation per unit of log-reward, m")
    below_ref_limit_m: float = param(5.0, lo=0.0, doc="allowed height below the reference, m")
    below_ref_scale_m: float = param(2.0, lo=0.0, lo_open=True,
                                     doc="scale of the below-reference hinge, m")
    nz_max: float = param(5.0, lo=1.0, hi=9.0, doc="largest normal load factor, g")
    nz_min: float = param(-2.5, lo=-3.0, hi=1.0, doc="smallest normal load factor, g")
    nz_scale: float = param(0.5, lo=0.0, lo_open=True, doc="scale of the load-factor hinges, g")
    max_bank_deg: float = param(80.0, lo=0.0, hi=180.0, lo_open=True, doc="largest |bank|, deg")
    max_pitch_deg: float = param(30.0, lo=0.0, hi=90.0, lo_open=True, doc="largest |pitch|, deg")
    alpha_min_deg: float = param(-5.0, lo=-20.0, hi=0.0, doc="smallest angle of attack, deg")
    alpha_max_deg: float = param(20.0, lo=0.0, hi=45.0, doc="largest angle of attack, deg")
    max_sideslip_deg: float = param(2.0, lo=0.0, hi=30.0, doc="largest |sideslip|, deg")
    attitude_scale_deg: float = param(2.0, lo=0.0, lo_open=True,
                                      doc="scale of the bank/pitch/alpha/sideslip hinges, deg")
    min_clearance_m: float = param(30.0, lo=0.0, hi=500.0, doc="ground clearance below which the "
                                                                "clearance hinge acts, m")
    clearance_scale_m: float = param(2.0, lo=0.0, lo_open=True,
                                     doc="scale of the ground-clearance hinge, m")
    off_dem_penalty: float = param(1e4, lo=0.0, doc="penalty of a point outside the DEM (per point)")

    def __post_init__(self):
        validate(self)
        if self.alpha_min_deg >= self.alpha_max_deg:
            raise ConfigError(f"reward.alpha_min_deg = {self.alpha_min_deg} must be below "
                              f"alpha_max_deg = {self.alpha_max_deg}")


@dataclass(frozen=True)
class TFModelConfig:
    """The planner's prediction model (Stevens-Lewis, RK4) and the noise of paper Section 5.2.1."""

    dt_s: float = param(0.02, lo=0.001, hi=0.32, doc="RK4 step of the prediction model, s")
    far_dt_s: float = param(0.0, lo=0.0, hi=0.32,
                            doc="RK4 step of the intervals from far_from on (the far part of the "
                                "horizon, re-planned before it is flown), s; 0: dt_s throughout")
    far_from: int = param(12, lo=1, hi=64, doc="first control interval (0-based) integrated "
                                               "with far_dt_s")
    control_interval_s: float = param(0.32, lo=0.01, hi=2.0, doc="sample-and-hold interval, s")
    xcg: float = param(0.35, lo=0.1, hi=0.6, doc="cg of the prediction model, fraction of chord")
    position_noise_var_ft2: float = param(1.0, lo=0.0, lo_open=True,
                                          doc="turbulence: position perturbation variance per "
                                              "axis at control instants, ft^2")
    gps_noise_var_ft2: float = param(6.0, lo=0.0, lo_open=True,
                                     doc="GPS observation noise variance per axis, ft^2")
    replicates: str = param("structure", choices=("structure", "general"),
                            doc="'structure': one nominal rollout shared by all replicates, "
                                "positions offset per replicate (atmosphere along the nominal "
                                "altitude); 'general': one rollout per replicate")
    reuse_prefix: bool = param(True, doc="structure path: continue a rollout from the stored "
                                         "state where its controls first differ from a memo's "
                                         "(changes no number; false for benchmarks)")
    atmosphere: str = param("live", choices=("live", "frozen"),
                            doc="'live': density/Mach at the rolled-out altitude; 'frozen': at "
                                "the altitude observed at the start of the horizon")
    calibrate: bool = param(True, doc="prior mean of the engine spool rate and the aileron/"
                                      "rudder power: the stock f16's calibration when the plant "
                                      "is 'f16' (else the book's)")
    f16_aileron_scale: float = param(0.316, lo=0.0, hi=2.0, lo_open=True,
                                     doc="aileron control power of the stock f16 / book")
    f16_rudder_scale: float = param(0.564, lo=0.0, hi=2.0, lo_open=True,
                                    doc="rudder control power of the stock f16 / book")
    f16_spool_rate_factor: float = param(25.0, lo=0.01, hi=100.0,
                                         doc="power rate of the stock f16's engine / the book's "
                                             "(experiments/mismatch_fit.py)")

    def __post_init__(self):
        validate(self)
        steps = self.control_interval_s / self.dt_s
        if abs(steps - round(steps)) > 1e-9:
            raise ConfigError(f"model.control_interval_s = {self.control_interval_s} must be a "
                              f"whole multiple of dt_s = {self.dt_s}")
        if self.far_dt_s > 0.0:
            far_steps = self.control_interval_s / self.far_dt_s
            if abs(far_steps - round(far_steps)) > 1e-9:
                raise ConfigError(f"model.control_interval_s = {self.control_interval_s} must be "
                                  f"a whole multiple of far_dt_s = {self.far_dt_s}")

    @property
    def steps_per_control(self) -> int:
        return int(round(self.control_interval_s / self.dt_s))

    @property
    def far_steps_per_control(self) -> int:
        """RK4 steps per interval from ``far_from`` on (``steps_per_control`` when ``far_dt_s``
        is 0)."""
        if self.far_dt_s == 0.0:
            return self.steps_per_control
        return int(round(self.control_interval_s / self.far_dt_s))


@dataclass(frozen=True)
class MismatchParameter:
    """Prior and random walk of one mismatch parameter (units of the parameter): ``x_0 ~ N(mean,
    prior_sd^2)`` (the mean of the control powers is the calibration, of the biases 0) and
    ``x_k = x_{k-1} + N(0, walk_sd^2)`` per control interval."""

    prior_sd: float = param(1.0, lo=0.0, hi=1000.0, doc="prior standard deviation")
    walk_sd: float = param(0.01, lo=0.0, hi=100.0, doc="random-walk standard deviation per "
                                                      "control interval")

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class InnovationScales:
    """Standard deviations of the unmodelled change of the exactly observed states over one control
    interval (the likelihood of the mismatch parameters, :mod:`~ppc_flight.terrain_following.filter`).
    The defaults are the residuals of the best constant mismatch fitted by least squares to a
    default flight with the stock f16 (``experiments/mismatch_fit.py``), rounded up: what nine
    constant parameters cannot explain (chiefly the engine's spool and control-dependent pitch
    and roll errors) is noise to the filter."""

    vt_fps: float = param(2.0, lo=0.0, lo_open=True, doc="airspeed, ft/s")
    alpha_deg: float = param(0.45, lo=0.0, lo_open=True, doc="angle of attack, deg")
    beta_deg: float = param(0.15, lo=0.0, lo_open=True, doc="sideslip, deg")
    p_dps: float = param(2.5, lo=0.0, lo_open=True, doc="roll rate, deg/s")
    q_dps: float = param(2.0, lo=0.0, lo_open=True, doc="pitch rate, deg/s")
    r_dps: float = param(0.8, lo=0.0, lo_open=True, doc="yaw rate, deg/s")

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class TFMismatchConfig:
    """Online estimation of the plant/model mismatch (where the stock f16 differs from
    the Stevens-Lewis model): nine slowly varying parameters in the filter's state (``problem.MISMATCH_NAMES``),
    estimated from the exactly observed states, sampled by the replicates
    (:mod:`~ppc_flight.terrain_following.filter`).  ``estimate = false`` holds them at their prior
    means (no correction, the fixed aileron/rudder calibration): the paper's filter."""

    estimate: bool = param(True, doc="estimate the mismatch parameters online")
    axial_accel: MismatchParameter = field(default_factory=lambda: MismatchParameter(1.0, 0.05))
    lift_accel: MismatchParameter = field(default_factory=lambda: MismatchParameter(3.0, 0.1))
    lift_slope: MismatchParameter = field(default_factory=lambda: MismatchParameter(100.0, 2.0))
    pitch_accel: MismatchParameter = field(default_factory=lambda: MismatchParameter(0.2, 0.005))
    pitch_stiffness: MismatchParameter = field(default_factory=lambda: MismatchParameter(5.0, 0.1))
    spool_rate: MismatchParameter = field(default_factory=lambda: MismatchParameter(0.5, 0.02))  # log
    roll_damping: MismatchParameter = field(default_factory=lambda: MismatchParameter(0.5, 0.02))
    aileron_power: MismatchParameter = field(default_factory=lambda: MismatchParameter(0.05, 0.002))
    rudder_power: MismatchParameter = field(default_factory=lambda: MismatchParameter(0.1, 0.004))
    innovation: InnovationScales = field(default_factory=InnovationScales)

    def __post_init__(self):
        validate(self)

    def parameters(self) -> tuple[MismatchParameter, ...]:
        """The nine parameters in the state's order (``problem.MISMATCH_NAMES``)."""
        return (self.axial_accel, self.lift_accel, self.lift_slope, self.pitch_accel,
                self.pitch_stiffness, self.spool_rate, self.roll_damping, self.aileron_power,
                self.rudder_power)


def _default_same() -> SameConfig:
    return SameConfig(sampler="paper", step_size=(0.02, 0.3, 0.3, 0.3), proposal="block",
                      step_scaling="inv_sqrt_rho")


@dataclass(frozen=True)
class TFPlannerConfig(PlannerConfig):
    """Particle filter and SAME (paper Section 5.2.1: 50 particles, L = 8000 / 4000, rho +1 every
    1000 / 500 iterations, warm start shift + repeat last).  The schedules start at rho(1) = 1
    (Section 3.1) and hold it for one period: rho = 1..8 on both horizons.  ``same_later`` is
    ``None``: the later horizons use ``same``."""

    horizon: int = new_default(PlannerConfig, "horizon", 16)
    particles: int = new_default(PlannerConfig, "particles", 50)
    iterations_first: int = new_default(PlannerConfig, "iterations_first", 8000)
    iterations_later: int = new_default(PlannerConfig, "iterations_later", 4000)
    first_schedule: StepSchedule = new_default(
        PlannerConfig, "first_schedule", default_factory=lambda: StepSchedule(hold=1000, every=1000))
    later_schedule: StepSchedule = new_default(
        PlannerConfig, "later_schedule", default_factory=lambda: StepSchedule(hold=500, every=500))
    warm_start: str = new_default(PlannerConfig, "warm_start", "repeat")
    same: SameConfig = new_default(PlannerConfig, "same", default_factory=_default_same)


@dataclass(frozen=True)
class TFFlightConfig:
    """The closed-loop flight."""

    duration_s: float = param(30.0, lo=0.32, hi=7200.0,
                              doc="flown time, s (the flight also ends with the reference)")
    start_agl_m: float = param(50.0, lo=10.0, hi=1000.0, doc="start height above the DEM, m")
    speed_kmh: float = param(600.0, lo=300.0, hi=1200.0, doc="trimmed start speed, km/h")

    def __post_init__(self):
        validate(self)


#: the named turbulence levels: (MIL-F-8785C severity, wind at 20 ft AGL in ft/s) of JSBSim's
#: Dryden model
TURBULENCE_LEVELS = {"none": (0, 0.0), "light": (3, 25.0), "moderate": (4, 50.0),
                     "severe": (6, 75.0)}


@dataclass(frozen=True)
class TFDisturbanceConfig:
    """The weather the plant flies in (the truth; the planner knows none of it): JSBSim's
    MIL-F-8785C turbulence and a steady wind, seeded from the flight's seed.  ``turbulence``
    names a level of :data:`TURBULENCE_LEVELS` or ``"custom"``, which takes
    ``turbulence_severity`` and ``turbulence_wind_20ft_fps`` as given."""

    turbulence: str = param("none", choices=tuple(TURBULENCE_LEVELS) + ("custom",),
                            doc="turbulence level (none, light 3 / 25 ft/s, moderate 4 / 50 ft/s, "
                                "severe 6 / 75 ft/s) or 'custom'")
    turbulence_severity: int = param(0, choices=tuple(range(8)),
                                     doc="MIL-F-8785C severity of 'custom' turbulence (0 off .. 7)")
    turbulence_wind_20ft_fps: float = param(0.0, lo=0.0, hi=300.0,
                                            doc="wind at 20 ft AGL of 'custom' turbulence, ft/s")
    wind_kts: float = param(0.0, lo=0.0, hi=200.0, doc="steady wind speed, kt")
    wind_from_deg: float = param(0.0, lo=0.0, hi=360.0,
                                 doc="direction the steady wind blows from, deg from true north")

    def __post_init__(self):
        validate(self)

    def turbulence_setting(self) -> tuple[int, float]:
        """``(severity, wind at 20 ft in ft/s)`` of the turbulence."""
        if self.turbulence == "custom":
            return int(self.turbulence_severity), float(self.turbulence_wind_20ft_fps)
        return TURBULENCE_LEVELS[self.turbulence]

    def plant_fields(self) -> dict:
        """The :class:`~ppc_flight.aircraft.jsbsim_plant.PlantConfig` fields of this weather."""
        severity, wind_20ft = self.turbulence_setting()
        return {"turbulence_severity": severity, "turbulence_wind_20ft_fps": wind_20ft,
                "wind_kts": float(self.wind_kts), "wind_from_deg": float(self.wind_from_deg)}


@dataclass(frozen=True)
class TFWindEstimateConfig:
    """Online estimation of the steady wind (north, east, down in the terrain grid's frame, ft/s):
    a Kalman filter of the positions and the wind from the GPS positions against the model's
    air-relative displacement (:mod:`~ppc_flight.terrain_following.wind`); the planner predicts
    with its mean.  ``estimate = false``: calm air assumed (the paper's model)."""

    estimate: bool = param(False, doc="estimate the steady wind online")
    prior_sd_fps: float = param(50.0, lo=0.0, hi=500.0, lo_open=True,
                                doc="prior standard deviation of each horizontal component, ft/s")
    prior_sd_down_fps: float = param(5.0, lo=0.0, hi=100.0, lo_open=True,
                                     doc="prior standard deviation of the vertical component, ft/s")
    walk_sd_fps: float = param(0.3, lo=0.0, hi=50.0,
                               doc="random walk of each component per control interval, ft/s "
                                   "(0.3: a steady wind; about 5 in moderate or severe "
                                   "turbulence, the gusts' change over one interval)")

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class TFConfig:
    """Everything of one terrain-following run except the terrain, route and aircraft: the
    planner and its models, the flight, and the weather the plant flies in (``disturbance``)."""

    name: str = param("paper", doc="label of the configuration")
    reward: TFRewardConfig = field(default_factory=TFRewardConfig)
    model: TFModelConfig = field(default_factory=TFModelConfig)
    planner: TFPlannerConfig = field(default_factory=TFPlannerConfig)
    mismatch: TFMismatchConfig = field(default_factory=TFMismatchConfig)
    flight: TFFlightConfig = field(default_factory=TFFlightConfig)
    wind_estimate: TFWindEstimateConfig = field(default_factory=TFWindEstimateConfig)
    disturbance: TFDisturbanceConfig = field(default_factory=TFDisturbanceConfig)

    def __post_init__(self):
        validate(self)


def load_config(path: str | Path | None = None) -> TFConfig:
    """The configuration in TOML file ``path`` (default: the shipped ``f16_paper.toml``)."""
    return load_toml(TFConfig, shipped(DEFAULT_CONFIG) if path is None else path)
