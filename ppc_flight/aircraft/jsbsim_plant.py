"""The F-16 plant: a JSBSim aircraft flown by Stevens-Lewis controls over a DEM.

The plant is the "real" aircraft of the terrain-following experiment.  Each step of ``dt_s``::

    u_pos  = actuator_step(u_pos, u_cmd, dt)          # ppc_flight.aircraft.actuators (same as planner)
    JSBSim surfaces <- u_pos (FCS switched off), terrain elevation <- source DEM under the aircraft
    JSBSim.run();  x = state in the Stevens-Lewis convention;  status check;  log row

**Controls** ``u = [throttle 0-1, elevator deg, aileron deg, rudder deg]`` with the Stevens-Lewis
signs and limits (+-25, +-21.5, +-30 deg).  Mapping to JSBSim (``simulation/models/FGFCS/enabled =
0`` after trim): ``fcs/elevator-pos-rad = +el``, ``fcs/rudder-pos-rad = +rdr`` and
``fcs/aileron-pos-rad = -ail`` (radians; the stock model's aileron sign is the reverse of the
book's: its ``Clda`` is +0.05 per rad where the book's DLDA is -0.05 per 20 deg).  Throttle: the
stock ``f16`` engine (F100-PW-229, ``augmethod`` 2) reads ``fcs/throttle-pos-norm`` 0-1 dry and 1-2
afterburner, so it gets the book's commanded power ``tgear(thtl) / 50`` (idle 0, MIL 1 at thtl =
0.77, max 2); the ``f16sl`` aircraft reads ``thtl`` itself.

**State** ``x`` (13,) exactly as ``ppc_flight.aircraft.stevens_lewis``: ``[VT ft/s, alpha, beta, phi,
theta, psi rad, P, Q, R rad/s, pn ft north, pe ft east, h ft up, pow 0-100]`` with ``pn, pe`` in
the terrain-grid frame of :mod:`ppc_flight.aircraft.frames` and ``psi`` from grid north (continuous, not
wrapped).  ``VT, alpha, beta`` are of the velocity relative to the air mass (the air data; the
positions are the ground track, so with wind they drift from the air velocity).  ``pow``: for ``f16sl`` the engine state of its power-lag system; for the
stock ``f16`` the book power level whose Stevens-Lewis thrust equals JSBSim's present thrust at
the present altitude and Mach (so that the planner's engine starts from the plant's thrust).

**Ground**: the plant flies over the truth, the source DEM (bilinear in its own CRS,
:class:`~ppc_flight.terrain.source.SourceDem`, sampled through its lattice sampler): JSBSim's
terrain elevation, the AGL and ground contact all use it, never the planner's working surface.

**Noise** (paper §5.2): position perturbations ``N(0, position_noise_var_ft2)`` per axis
(pn, pe, h) at control instants, i.e. at the end of every :meth:`F16Plant.hold`; observations are
the state with ``N(0, gps_noise_var_ft2)`` per axis on ``pn, pe, h`` and the other states exact.
Optionally JSBSim's own MIL-F-8785C (Dryden) turbulence, seeded from the plant's generator
(``simulation/randomseed`` and ``atmosphere/randomseed``), and a steady wind
(``atmosphere/wind-north-fps``, ``-east-fps``), both set only through properties JSBSim has
(checked against its catalog).  JSBSim trims in calm air (its trim clears the wind), so the wind
starts at the trimmed start: the aircraft flies into it, with a step in the air data that the
controller absorbs within a few seconds.  JSBSim drives the MIL-F-8785C low-altitude model by the altitude
above *sea level*: above 2000 ft ASL the medium/high-altitude model applies however low the
aircraft flies over the terrain (:func:`turbulence_regime`).  All draws come from the plant's
``numpy.random.Generator``; the same seed gives the same flight.

**Integration**: JSBSim's rotational rate and attitude integrators are set to Adams-Bashforth 3.
With JSBSim's default (rectangular Euler) a 5 deg aileron doublet of ``f16sl`` at 1/120 s ends
0.66 deg of bank (1.2 %) away from the book model's RK4 and the error is first order in dt; with
AB3 0.28 deg (see ``tests/test_f16_plant_f16sl.py``).  JSBSim's start-up banner is switched off
(``FGJSBBase().debug_lvl = 0``, process-wide).

Example
-------
>>> import numpy as np
>>> from ppc_flight.aircraft import stevens_lewis as sl
>>> from ppc_flight.terrain.dem import Terrain
>>> terrain = Terrain.from_array(np.full((41, 41), 100.0), dx_m=500.0)
>>> ic = InitialCondition(east_m=terrain.x0_m + 10_000.0, north_m=terrain.y0_m + 10_000.0,
...                       agl_m=150.0, psi_deg=45.0)
>>> plant = F16Plant(PlantConfig(), terrain, ic, np.random.default_rng(0))
>>> plant.hold(plant.trim.u, 0.32).value, plant.log().data.shape
('running', (39, 30))
>>> round(float(np.degrees(plant.state()[sl.PSI])), 1)
45.0

**Terminal status** (checked after every step; the run stops, nothing is raised): ``ground_contact``
(CG AGL below ``min_agl_m``; the default 8 m exceeds the distance of every contact point of the F-16
from its CG, so JSBSim's gear/structure contacts never touch), ``loss_of_control`` (alpha, beta,
phi or theta beyond limits), ``non_finite``, ``off_terrain`` (no DEM or outside the frame's fit).

Why one module of this length: it is one object -- the JSBSim aircraft behind the project's plant
interface -- whose set-up, trim, surfaces, terrain, noise, log and terminal statuses all act on the
same ``FGFDMExec`` in an order JSBSim dictates; apart they would only pass
that one handle around.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass, field
from enum import Enum

import jsbsim
import numpy as np

from ppc_flight.util.validation import param, validate
from ppc_flight.errors import PPCInputError
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.actuators import CONTROL_NAMES, ActuatorConfig, actuator_step
from ppc_flight.aircraft.frames import FT_PER_M, LocalFrame
from ppc_flight.aircraft.f16sl import AIRCRAFT_DIR
from ppc_flight.util.jit import kernel

AIRCRAFT = ("f16", "f16sl")
#: JSBSim aircraft path holding ``f16sl`` (this repository's ``aircraft/``).
#: Columns of :attr:`PlantLog.data`.
LOG_COLUMNS = (("t_s",) + sl.STATE_NAMES + tuple("cmd_" + n for n in CONTROL_NAMES)
               + tuple("pos_" + n for n in CONTROL_NAMES)
               + ("terrain_m", "agl_m", "nz_g", "thrust_lbf", "mach", "wind_north_fps",
                  "wind_east_fps", "wind_down_fps"))
_KTS_PER_FPS = 0.3048 * 3600.0 / 1852.0

#: JSBSim's ``atmosphere/turb-type`` of the MIL-F-8785C Dryden model
MILSPEC_DRYDEN = 3
#: altitudes above sea level (ft) between which JSBSim's MIL-F-8785C turbulence blends its
#: low-altitude model into its medium/high-altitude one (``FGWinds::Turbulence(AltitudeASL)``)
LOW_ALTITUDE_FT, HIGH_ALTITUDE_FT = 1000.0, 2000.0


def wind_ned_fps(speed_kts: float, from_deg: float) -> tuple[float, float]:
    """The (north, east) components (ft/s, true north) of a wind of ``speed_kts`` blowing from
    ``from_deg`` (degrees from true north, the meteorological convention: 270 blows east).

    >>> [round(v, 6) for v in wind_ned_fps(10.0, 270.0)]
    [0.0, 16.878099]
    """
    speed = speed_kts / _KTS_PER_FPS
    to = math.radians(from_deg + 180.0)
    return round(speed * math.cos(to), 12), round(speed * math.sin(to), 12)


def turbulence_regime(h_asl_ft: np.ndarray) -> dict:
    """The shares of the samples ``h_asl_ft`` in each regime of JSBSim's MIL-F-8785C turbulence:
    ``low`` (below 1000 ft ASL), ``blend`` (1000-2000 ft: the two models interpolated) and
    ``high`` (above 2000 ft: the medium/high-altitude model, whatever the height above ground)."""
    h = np.asarray(h_asl_ft, dtype=float)
    h = h[np.isfinite(h)]
    n = max(h.size, 1)
    return {"low": float(np.sum(h < LOW_ALTITUDE_FT)) / n,
            "blend": float(np.sum((h >= LOW_ALTITUDE_FT) & (h <= HIGH_ALTITUDE_FT))) / n,
            "high": float(np.sum(h > HIGH_ALTITUDE_FT)) / n}


def _set(fdm, catalog: set, name: str, value) -> None:
    """``fdm[name] = value`` for a property of JSBSim's ``catalog`` (its names;
    ``set_property_value`` would create a misspelled one silently)."""
    if name not in catalog:
        raise RuntimeError(f"JSBSim has no property {name!r}")
    fdm[name] = value
_RAD = math.pi / 180.0
_ADAMS_BASHFORTH_3 = 4   # JSBSim integrator code


@dataclass(frozen=True)
class _AircraftIO:
    """JSBSim properties the plant writes (throttle, elevator, aileron, rudder) with the factor
    from the book's degrees, and what it reads for thrust and engine power."""

    writes: tuple[str, str, str, str]
    gains: tuple[float, float, float]
    trimmed: tuple[str, str, str, str]
    thrust: str
    power: str | None


_IO = {
    "f16": _AircraftIO(
        writes=("fcs/throttle-pos-norm", "fcs/elevator-pos-rad", "fcs/aileron-pos-rad",
                "fcs/rudder-pos-rad"),
        gains=(_RAD, -_RAD, _RAD),
        trimmed=("fcs/throttle-pos-norm", "fcs/elevator-pos-rad", "fcs/aileron-pos-rad",
                 "fcs/rudder-pos-rad"),
        thrust="propulsion/engine/thrust-lbs", power=None),
    "f16sl": _AircraftIO(
        writes=("fcs/throttle-cmd-norm", "fcs/sl-elevator-cmd-deg", "fcs/sl-aileron-cmd-deg",
                "fcs/sl-rudder-cmd-deg"),
        gains=(1.0, 1.0, 1.0),
        trimmed=("fcs/throttle-cmd-norm", "fcs/sl-elevator-deg", "fcs/sl-aileron-deg",
                 "fcs/sl-rudder-deg"),
        thrust="systems/sl-engine/thrust-lbf", power="systems/sl-engine/power-pct"),
}


class Status(str, Enum):
    """Why the plant stopped (``running`` while it has not)."""

    RUNNING = "running"
    GROUND_CONTACT = "ground_contact"
    LOSS_OF_CONTROL = "loss_of_control"
    NON_FINITE = "non_finite"
    OFF_TERRAIN = "off_terrain"


@dataclass(frozen=True)
class PlantConfig:
    """JSBSim plant settings; the noise defaults are the paper's (§5.2)."""

    aircraft: str = param("f16", choices=AIRCRAFT,
                          doc="JSBSim aircraft: stock f16 (mismatch) or f16sl (Stevens-Lewis)")
    dt_s: float = param(1.0 / 120.0, lo=1e-4, hi=0.05, doc="JSBSim integration step, s")
    min_agl_m: float = param(8.0, lo=0.0, hi=1000.0,
                             doc="ground_contact when the CG is lower above the terrain, m")
    alpha_limits_deg: tuple[float, float] = param((-20.0, 45.0), lo=-90.0, hi=90.0,
                                                  doc="loss_of_control outside this alpha range")
    max_abs_beta_deg: float = param(30.0, lo=0.0, hi=90.0, lo_open=True,
                                    doc="loss_of_control beyond this |sideslip|")
    max_abs_phi_deg: float = param(120.0, lo=0.0, hi=180.0, lo_open=True,
                                   doc="loss_of_control beyond this |bank|")
    max_abs_theta_deg: float = param(80.0, lo=0.0, hi=90.0, lo_open=True,
                                     doc="loss_of_control beyond this |pitch|")
    position_noise_var_ft2: float = param(1.0, lo=0.0, hi=1e4,
                                          doc="turbulence: position perturbation variance per "
                                              "axis at control instants, ft^2")
    gps_noise_var_ft2: float = param(6.0, lo=0.0, hi=1e4,
                                     doc="GPS observation noise variance per axis, ft^2")
    turbulence_severity: int = param(0, choices=tuple(range(8)),
                                     doc="JSBSim's MIL-F-8785C turbulence severity (0 off, 3 light, "
                                         "4 moderate, 6 severe)")
    turbulence_wind_20ft_fps: float = param(0.0, lo=0.0, hi=300.0,
                                            doc="wind at 20 ft AGL of the turbulence model, ft/s "
                                                "(25 / 50 / 75: light / moderate / severe)")
    wind_kts: float = param(0.0, lo=0.0, hi=200.0, doc="steady wind speed, kt")
    wind_from_deg: float = param(0.0, lo=0.0, hi=360.0,
                                 doc="direction the steady wind blows from, deg from true north")
    actuators: ActuatorConfig = field(default_factory=ActuatorConfig)

    def __post_init__(self):
        validate(self)
        lo, hi = self.alpha_limits_deg
        if not lo < hi:
            raise PPCInputError(f"alpha_limits_deg = {self.alpha_limits_deg!r}: lower must be "
                                f"below upper")


@dataclass(frozen=True)
class InitialCondition:
    """Where and how the flight starts: grid position, height, grid heading, true airspeed.

    The height is ``agl_m`` above the DEM unless ``alt_m`` (above sea level) is given;
    :meth:`at_lonlat` places the start by WGS84 longitude/latitude instead of grid metres.
    """

    east_m: float = param(0.0, doc="start easting in the terrain CRS, m")
    north_m: float = param(0.0, doc="start northing in the terrain CRS, m")
    agl_m: float = param(50.0, lo=0.0, hi=15000.0, lo_open=True,
                         doc="start height above the terrain, m")
    alt_m: float | None = param(None, doc="start altitude above sea level, m (overrides agl_m)")
    psi_deg: float = param(0.0, lo=-360.0, hi=360.0, doc="heading from grid north, deg")
    vt_fps: float = param(600.0 / 1.09728, lo=200.0, hi=1500.0,
                          doc="true airspeed, ft/s (default 600 km/h)")

    def __post_init__(self):
        validate(self)
        for name in ("east_m", "north_m"):
            if not math.isfinite(getattr(self, name)):
                raise PPCInputError(f"{name} = {getattr(self, name)!r} must be finite")
        if self.alt_m is not None and not -500.0 <= self.alt_m <= 15000.0:
            raise PPCInputError(f"alt_m = {self.alt_m!r} is out of range: allowed [-500.0, 15000.0]")

    @classmethod
    def at_lonlat(cls, terrain, lon_deg: float, lat_deg: float, **fields) -> "InitialCondition":
        """The start at WGS84 ``lon_deg``, ``lat_deg`` (converted by ``terrain.lonlat_to_local``)."""
        east, north = terrain.lonlat_to_local(np.array([lon_deg]), np.array([lat_deg]))
        return cls(east_m=float(east[0]), north_m=float(north[0]), **fields)


@dataclass(frozen=True)
class JSBSimTrim:
    """JSBSim's trim: controls ``u`` (4,), state ``x`` (13,), and what the trim left over."""

    u: np.ndarray
    x: np.ndarray
    alpha_deg: float
    thrust_lbf: float
    residual: float  # max |udot, vdot, wdot| (ft/s^2) and |pdot, qdot, rdot| (rad/s^2) after trim


@dataclass(frozen=True)
class PlantLog:
    """Every plant step: ``data`` (n, len(LOG_COLUMNS)); :meth:`column` by name."""

    data: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.data[:, LOG_COLUMNS.index(name)]

    @property
    def x(self) -> np.ndarray:
        """(n, 13) states."""
        return self.data[:, 1:14]


@kernel
def _power_from_thrust(thrust_lbf, h_ft, mach, model, out):
    for k in range(thrust_lbf.shape[0]):
        t_idle = sl.thrust(0.0, h_ft[k], mach[k], model)
        t_mil = sl.thrust(50.0, h_ft[k], mach[k], model)
        t_max = sl.thrust(100.0, h_ft[k], mach[k], model)
        t = thrust_lbf[k]
        p = 50.0 * (t - t_idle) / (t_mil - t_idle) if t < t_mil else \
            50.0 + 50.0 * (t - t_mil) / (t_max - t_mil)
        out[k] = min(max(p, 0.0), 100.0)


def power_from_thrust(thrust_lbf, h_ft, mach) -> np.ndarray:
    """The Stevens-Lewis power level (0-100) whose book thrust at altitude ``h_ft`` and ``mach``
    equals ``thrust_lbf`` (all (n,)); the inverse of the piecewise-linear ``sl.thrust`` in power,
    clipped to 0-100."""
    thrust_lbf, h_ft, mach = (np.ascontiguousarray(a, dtype=float)
                              for a in (thrust_lbf, h_ft, mach))
    out = np.empty_like(thrust_lbf)
    _power_from_thrust(thrust_lbf, h_ft, mach, sl.model_vector(), out)
    return out


class F16Plant:
    """A trimmed JSBSim F-16 over ``terrain`` (duck-typed ``ppc_flight.terrain.dem.Terrain``).

    ``F16Plant(config, terrain, ic, rng)`` loads the aircraft, sets it at ``ic`` (gear up, engine
    running), trims it level (:attr:`trim`; :class:`PPCInputError` when JSBSim cannot trim), runs
    one step at the trim (JSBSim's engine settles; ``t_s = 0`` there, one step past ``ic``) and
    takes the surfaces over from JSBSim's FCS.  ``frame`` (default: a :class:`LocalFrame` centred
    on ``ic``) may be shared with the reference and the planner; :meth:`set_terrain` expects a
    terrain in the same CRS.  Then :meth:`step` / :meth:`hold` fly it until :attr:`status` is no
    longer ``running``; :meth:`state`, :meth:`observe`, :meth:`log` report.
    """

    def __init__(self, config: PlantConfig, terrain, ic: InitialCondition,
                 rng: np.random.Generator, *, frame: LocalFrame | None = None):
        if not isinstance(rng, np.random.Generator):
            raise PPCInputError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.config = config
        self._io = _IO[config.aircraft]
        self._use_terrain(terrain)
        self.rng = rng
        self.frame = frame if frame is not None else LocalFrame(terrain, ic.east_m, ic.north_m)
        f = self.frame
        self._frame_box_m = (f.centre_east_m - f.radius_m, f.centre_east_m + f.radius_m,
                             f.centre_north_m - f.radius_m, f.centre_north_m + f.radius_m)
        self._limits_rad = tuple(math.radians(v) for v in (
            *config.alpha_limits_deg, config.max_abs_beta_deg, config.max_abs_phi_deg,
            config.max_abs_theta_deg))
        act = config.actuators
        self._act = (act.tau_s_array(), act.rate_array(), act.lo_array(), act.hi_array())
        self._lo, self._hi = act.lo_array(), act.hi_array()
        self.status = Status.RUNNING
        self.status_detail = ""
        self._rows = array("d")   # the log, flat: n_steps x len(LOG_COLUMNS)
        self._fdm = self._load(config)
        self.trim = self._trim(ic)

    # ----------------------------------------------------------------------------- set-up
    def _load(self, config: PlantConfig) -> jsbsim.FGFDMExec:
        jsbsim.FGJSBBase().debug_lvl = 0
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        if config.aircraft == "f16sl":
            fdm.set_aircraft_path(str(AIRCRAFT_DIR))
            if not (AIRCRAFT_DIR / "f16sl" / "f16sl.xml").is_file():
                raise PPCInputError(f"aircraft f16sl not found under {AIRCRAFT_DIR}")
        if not fdm.load_model(config.aircraft):
            raise PPCInputError(f"JSBSim could not load aircraft {config.aircraft!r}")
        fdm.set_dt(config.dt_s)
        for name in ("rate/rotational", "position/rotational"):
            fdm[f"simulation/integrator/{name}"] = _ADAMS_BASHFORTH_3
        pm = fdm.get_property_manager()
        self._node = lambda name: pm.get_node(name, False)
        return fdm

    def _use_terrain(self, terrain) -> None:
        """Settle the per-step terrain sampler: the source DEM, the truth, through its fast
        lattice sampler (:meth:`~ppc_flight.terrain.source.SourceDem.lattice`) when the terrain
        has one (:class:`ppc_flight.terrain.dem.Terrain`), else ``elevation_m``."""
        self.terrain = terrain
        if getattr(terrain, "source_dem", None) is not None:
            ny, nx = terrain.shape
            lattice = terrain.source_dem.lattice(
                terrain.x0_m, terrain.y0_m, terrain.x0_m + (nx - 1) * terrain.dx_m,
                terrain.y0_m + (ny - 1) * terrain.dy_m)
            self._elevation = lattice.elevation_m
        else:
            self._elevation = lambda e, n: float(
                terrain.elevation_m(np.array([e]), np.array([n]))[0])

    def _trim(self, ic: InitialCondition) -> JSBSimTrim:
        fdm, cfg = self._fdm, self.config
        ground_m = self._elevation(ic.east_m, ic.north_m)
        if not math.isfinite(ground_m):
            raise PPCInputError(f"initial position east_m = {ic.east_m}, north_m = {ic.north_m} "
                                f"has no terrain elevation (outside the DEM or nodata)")
        agl_m = ic.agl_m if ic.alt_m is None else ic.alt_m - ground_m
        if not agl_m > 0.0:
            raise PPCInputError(f"alt_m = {ic.alt_m} is not above the terrain ({ground_m:.1f} m) "
                                f"at east_m = {ic.east_m}, north_m = {ic.north_m}")
        lon, lat = self.frame.to_lonlat(*self._pn_pe(ic.east_m, ic.north_m))
        _, _, conv = self.frame.navigation(float(lat[0]), float(lon[0]))
        fdm["ic/lat-geod-deg"] = float(lat[0])
        fdm["ic/long-gc-deg"] = float(lon[0])
        fdm["ic/terrain-elevation-ft"] = ground_m * FT_PER_M
        fdm["ic/h-agl-ft"] = agl_m * FT_PER_M
        fdm["ic/vt-kts"] = ic.vt_fps * _KTS_PER_FPS
        fdm["ic/psi-true-deg"] = (ic.psi_deg - math.degrees(conv)) % 360.0
        fdm["ic/gamma-deg"] = 0.0
        catalog = {entry.split(" (")[0] for entry in fdm.get_property_catalog()}
        if cfg.turbulence_severity > 0:
            for seed in ("simulation/randomseed", "atmosphere/randomseed"):
                _set(fdm, catalog, seed, int(self.rng.integers(0, 2**31 - 1)))
        fdm.run_ic()
        fdm["gear/gear-cmd-norm"] = 0.0
        fdm["gear/gear-pos-norm"] = 0.0
        fdm["propulsion/set-running"] = -1
        where = (f"aircraft {cfg.aircraft!r} at vt_fps = {ic.vt_fps:.1f}, agl_m = {agl_m:.1f}, "
                 f"terrain {ground_m:.1f} m")
        try:
            fdm["simulation/do_simple_trim"] = 1
        except jsbsim.TrimFailureError as e:
            raise PPCInputError(f"JSBSim could not trim {where}: {e}") from None
        fdm.run()  # one step at the trimmed throttle: the engine state settles
        residual = max(abs(fdm[f"accelerations/{a}dot-ft_sec2"]) for a in "uvw")
        residual = max(residual, *(abs(fdm[f"accelerations/{a}dot-rad_sec2"]) for a in "pqr"))
        u = self._trimmed_controls()
        if cfg.aircraft == "f16":
            fdm["simulation/models/FGFCS/enabled"] = 0
        self._bind_nodes()
        self._write_controls(u)
        if cfg.aircraft == "f16sl":
            fdm["fcs/sl-direct"] = 1.0
        if cfg.wind_kts > 0.0:          # after the trim, which JSBSim does in calm air
            north, east = wind_ned_fps(cfg.wind_kts, cfg.wind_from_deg)
            _set(fdm, catalog, "atmosphere/wind-north-fps", north)
            _set(fdm, catalog, "atmosphere/wind-east-fps", east)
        if cfg.turbulence_severity > 0:
            _set(fdm, catalog, "atmosphere/turb-type", MILSPEC_DRYDEN)
            _set(fdm, catalog, "atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps",
                 cfg.turbulence_wind_20ft_fps)
            _set(fdm, catalog, "atmosphere/turbulence/milspec/severity", cfg.turbulence_severity)
        if not np.all((u >= self._lo) & (u <= self._hi)):
            raise PPCInputError(f"JSBSim trim of {where} needs controls {np.round(u, 3).tolist()} "
                                f"outside the limits {self._lo.tolist()} .. {self._hi.tolist()}")
        self._t0 = fdm["simulation/sim-time-sec"]
        self._hold_clock_s = 0.0
        self._u_pos = u[None, :].copy()
        self._u_cmd = u.tolist()
        self._psi = None
        self._read()
        if self.status is not Status.RUNNING:
            raise PPCInputError(f"the trimmed start of {where} is already terminal: "
                                f"{self.status_detail}")
        self._log_row()
        return JSBSimTrim(u=u.copy(), x=self.state(), alpha_deg=math.degrees(self._x[sl.ALPHA]),
                          thrust_lbf=self._thrust, residual=float(residual))

    def _pn_pe(self, east_m: float, north_m: float):
        return ((north_m - self.frame.origin_north_m) * FT_PER_M,
                (east_m - self.frame.origin_east_m) * FT_PER_M)

    def _trimmed_controls(self) -> np.ndarray:
        """The trimmed controls (4,) in the book's units, read back from JSBSim."""
        io = self._io
        thr, el, ail, rdr = (self._fdm[name] for name in io.trimmed)
        if self.config.aircraft == "f16":   # the stock engine reads tgear(thtl) / 50
            thr = sl.tgear_inverse(50.0 * thr)
        g_el, g_ail, g_rdr = io.gains
        return np.array([thr, el / g_el, ail / g_ail, rdr / g_rdr])

    def _write_controls(self, pos):
        thtl, el, ail, rdr = pos
        self._w_thr.set_double_value(sl.tgear(thtl) / 50.0 if self._tgear else thtl)
        self._w_el.set_double_value(el * self._g_el)
        self._w_ail.set_double_value(ail * self._g_ail)
        self._w_rdr.set_double_value(rdr * self._g_rdr)

    def _bind_nodes(self):
        n, io = self._node, self._io
        self._w_thr, self._w_el, self._w_ail, self._w_rdr = (n(p) for p in io.writes)
        self._g_el, self._g_ail, self._g_rdr = io.gains
        self._tgear = self.config.aircraft == "f16"
        self._w_terrain = n("position/terrain-elevation-asl-ft")
        cfg = self.config
        # the air data: relative to the air mass; in calm air the body velocity relative to the
        # ground is the same (to JSBSim's rounding, ~1e-12 ft/s) and is read instead
        calm = cfg.wind_kts == 0.0 and cfg.turbulence_severity == 0
        velocity = "velocities/{}-fps" if calm else "velocities/{}-aero-fps"
        self._r_nodes = [n(p) for p in (
            *(velocity.format(axis) for axis in "uvw"),
            "attitude/phi-rad",
            "attitude/theta-rad", "attitude/psi-rad", "velocities/p-rad_sec",
            "velocities/q-rad_sec", "velocities/r-rad_sec", "position/lat-geod-deg",
            "position/long-gc-deg", "position/h-sl-ft", "accelerations/Nz",
            io.thrust, "velocities/mach", "simulation/sim-time-sec",
            "atmosphere/total-wind-north-fps", "atmosphere/total-wind-east-fps",
            "atmosphere/total-wind-down-fps")]
        self._pow_node = n(io.power) if io.power is not None else None

    # ----------------------------------------------------------------------------- stepping
    def _read(self):
        """Read JSBSim into the S-L state, feed it the terrain under the aircraft, check status."""
        (u, v, w, phi, theta, psi_true, p, q, r, lat, lon, h, nz, thrust, mach, t, wind_n, wind_e,
         wind_d) = [nd.get_double_value() for nd in self._r_nodes]
        frame = self.frame
        pn, pe, conv = frame.navigation(lat, lon)
        psi = psi_true + conv
        if self._psi is None:
            psi = (psi + math.pi) % (2.0 * math.pi) - math.pi
        else:  # continuous heading: nearest 2*pi multiple to the previous value
            psi -= 2.0 * math.pi * round((psi - self._psi) / (2.0 * math.pi))
        self._psi = psi
        vt = math.sqrt(u * u + v * v + w * w)
        alpha = math.atan2(w, u)
        beta = math.asin(min(max(v / vt, -1.0), 1.0)) if vt > 0.0 else 0.0
        east_m = pe / FT_PER_M + frame.origin_east_m
        north_m = pn / FT_PER_M + frame.origin_north_m
        ground = self._elevation(east_m, north_m)
        self._x = [vt, alpha, beta, phi, theta, psi, p, q, r, pn, pe, h, math.nan]
        self._t, self._ground_m, self._nz, self._thrust, self._mach = (
            t - self._t0, ground, nz, thrust, mach)
        c, s = math.cos(conv), math.sin(conv)       # the wind in the grid frame
        self._wind = (c * wind_n - s * wind_e, s * wind_n + c * wind_e, wind_d)
        self._agl_m = h / FT_PER_M - ground
        a_lo, a_hi, b_max, phi_max, theta_max = self._limits_rad
        e_lo, e_hi, n_lo, n_hi = self._frame_box_m
        if not math.isfinite(vt + alpha + beta + phi + theta + psi + p + q + r + pn + pe + h):
            self._stop(Status.NON_FINITE, "non-finite state")
        elif not (math.isfinite(ground) and e_lo <= east_m <= e_hi and n_lo <= north_m <= n_hi):
            self._stop(Status.OFF_TERRAIN, f"no terrain at east {east_m:.0f} m, north "
                                           f"{north_m:.0f} m (outside the DEM or the frame)")
        elif self._agl_m < self.config.min_agl_m:
            self._stop(Status.GROUND_CONTACT, f"AGL {self._agl_m:.2f} m < min_agl_m "
                                              f"{self.config.min_agl_m} m")
        elif (not a_lo <= alpha <= a_hi or abs(beta) > b_max or abs(phi) > phi_max
              or abs(theta) > theta_max):
            self._stop(Status.LOSS_OF_CONTROL,
                       f"alpha {math.degrees(alpha):.1f}, beta {math.degrees(beta):.1f}, "
                       f"phi {math.degrees(phi):.1f}, theta {math.degrees(theta):.1f} deg beyond "
                       f"the limits")
        else:
            self._w_terrain.set_double_value(ground * FT_PER_M)

    def _stop(self, status: Status, detail: str):
        self.status = status
        self.status_detail = f"{status.value} at t = {self._t:.3f} s: {detail}"

    def _log_row(self):
        self._rows.extend((self._t, *self._x[:12], self._pow_or_nan(), *self._u_cmd,
                           *self._u_pos[0].tolist(), self._ground_m, self._agl_m, self._nz, self._thrust,
                           self._mach, *self._wind))

    def _pow_or_nan(self) -> float:
        return self._pow_node.get_double_value() if self._pow_node is not None else math.nan

    def check_controls(self, u_cmd) -> np.ndarray:
        """``u_cmd`` as a (4,) float array, or :class:`PPCInputError` naming the bad entry."""
        u = np.asarray(u_cmd, dtype=float)
        if u.shape != (4,):
            raise PPCInputError(f"controls must have shape (4,) = {CONTROL_NAMES}, got {u.shape}")
        bad = ~(np.isfinite(u) & (u >= self._lo) & (u <= self._hi))
        if bad.any():
            j = int(np.argmax(bad))
            raise PPCInputError(f"control {CONTROL_NAMES[j]} = {float(u[j])!r} is out of range: "
                                f"allowed [{self._lo[j]}, {self._hi[j]}]")
        return u

    def step(self, u_cmd) -> Status:
        """One JSBSim step of ``dt_s`` under the commands ``u_cmd`` (4,); returns :attr:`status`."""
        u = self.check_controls(u_cmd)
        if self.status is Status.RUNNING:
            self._step(u)
        return self.status

    def _step(self, u: np.ndarray):
        self._u_cmd = u.tolist()
        self._u_pos = actuator_step(self._u_pos, u[None, :], self.config.dt_s, *self._act)
        self._write_controls(self._u_pos[0].tolist())
        self._fdm.run()
        self._read()
        self._log_row()

    def hold(self, u_cmd, duration_s: float) -> Status:
        """Hold ``u_cmd`` for ``duration_s``, then apply the paper's position perturbation (a
        control instant).  Stops early at a terminal status.

        The holds keep a clock of the requested time: each ends at the step nearest to the sum
        of all durations so far, so 0.32 s holds at dt = 1/120 s take 38 or 39 steps and the
        control instants never drift (error <= dt/2); steps taken with :meth:`step` in between
        restart that clock at the present time."""
        u = self.check_controls(u_cmd)
        if not (math.isfinite(duration_s) and duration_s > 0.0):
            raise PPCInputError(f"duration_s = {duration_s!r} must be positive")
        if self._t > self._hold_clock_s + 0.5 * self.config.dt_s:
            self._hold_clock_s = self._t
        self._hold_clock_s += duration_s
        n_steps = round((self._hold_clock_s - self._t) / self.config.dt_s)
        for _ in range(n_steps):
            if self.status is not Status.RUNNING:
                break
            self._step(u)
        if self.status is Status.RUNNING:
            self._perturb_position()
        return self.status

    def _perturb_position(self):
        """Add ``N(0, position_noise_var_ft2)`` to pn, pe, h (north, east, up) in JSBSim."""
        sd = math.sqrt(self.config.position_noise_var_ft2)
        if sd == 0.0:
            return
        dn, de, dh = self.rng.normal(0.0, sd, 3)
        fdm = self._fdm
        radius = fdm["position/radius-to-vehicle-ft"]
        lat_gc = math.radians(fdm["position/lat-gc-deg"])
        h = fdm["position/h-sl-ft"]
        # JSBSim's lat-gc/long are geocentric: a small north/east move is dn/r, de/(r cos lat)
        fdm["position/lat-gc-deg"] = math.degrees(lat_gc + dn / radius)
        fdm["position/long-gc-deg"] = fdm["position/long-gc-deg"] + math.degrees(
            de / (radius * math.cos(lat_gc)))
        fdm["position/h-sl-ft"] = h + dh
        self._read()

    # ----------------------------------------------------------------------------- reporting
    def state(self) -> np.ndarray:
        """The exact state (13,) in the Stevens-Lewis convention (see the module docstring)."""
        x = np.array(self._x)
        x[sl.POW] = self._power_pct()
        return x

    def observe(self) -> np.ndarray:
        """The state with GPS noise ``N(0, gps_noise_var_ft2)`` on pn, pe, h; (13,)."""
        x = self.state()
        x[[sl.PN, sl.PE, sl.H]] += self.rng.normal(0.0, math.sqrt(self.config.gps_noise_var_ft2), 3)
        return x

    def _power_pct(self) -> float:
        if self._pow_node is not None:
            return self._pow_node.get_double_value()
        return float(power_from_thrust(np.array([self._thrust]), np.array([self._x[sl.H]]),
                                       np.array([self._mach]))[0])

    @property
    def t_s(self) -> float:
        """Simulation time, s (0 at the trimmed start)."""
        return self._t

    @property
    def agl_m(self) -> float:
        """Height of the CG above the terrain under it, m."""
        return self._agl_m

    @property
    def u_pos(self) -> np.ndarray:
        """Present actuator positions (4,)."""
        return self._u_pos[0].copy()

    def set_terrain(self, terrain) -> None:
        """Replace the terrain under the aircraft; AGL and the status follow at once."""
        self._use_terrain(terrain)
        if self.status is Status.RUNNING:
            self._read()

    def log(self) -> PlantLog:
        """Every step so far (the trimmed start first); ``pow`` of ``f16`` filled from thrust."""
        data = np.frombuffer(self._rows, dtype=float).reshape(-1, len(LOG_COLUMNS)).copy()
        if self._pow_node is None:
            col = LOG_COLUMNS.index("pow")
            data[:, col] = power_from_thrust(data[:, LOG_COLUMNS.index("thrust_lbf")],
                                             data[:, LOG_COLUMNS.index("h_ft")],
                                             data[:, LOG_COLUMNS.index("mach")])
        return PlantLog(data=data)
