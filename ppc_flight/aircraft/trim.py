"""Trim of the Stevens-Lewis F-16: steady level/climbing flight, coordinated turn, pull-up.

Stevens & Lewis (2nd ed.) section 3.6.  The unknowns are ``z = [throttle, elevator, alpha,
aileron, rudder, beta]``; the attitude and body rates follow from the flight condition:

* rate-of-climb constraint, with ``a = cos(alpha) cos(beta)``,
  ``b = sin(phi) sin(beta) + cos(phi) sin(alpha) cos(beta)``::

      theta = atan((a b + sin(gamma) sqrt(a^2 - sin^2(gamma) + b^2)) / (a^2 - sin^2(gamma)))

* coordinated-turn constraint (Stevens & Lewis section 3.6), with ``G = psidot VT / g``,
  ``a = 1 - G tan(alpha) sin(beta)``, ``b = sin(gamma)/cos(beta)``, ``c = 1 + G^2 cos^2(beta)``::

      phi = atan(G cos(beta)/cos(alpha) ((a - b^2) + b tan(alpha) sqrt(c (1 - b^2) + G^2 sin^2(beta)))
                 / (a^2 - b^2 (1 + c tan^2(alpha))))

* body rates: turn ``P = -psidot sin(theta)``, ``Q = psidot sin(phi) cos(theta)``,
  ``R = psidot cos(phi) cos(theta)``; pull-up ``P = R = 0``, ``Q = pull-up rate``, ``phi = 0``;
* engine in equilibrium: ``POW = TGEAR(throttle)``.

``z`` solves ``[VTdot, alphadot, betadot, Pdot, Qdot, Rdot] = 0`` (scipy least squares inside
the control limits, alpha in [-10, 45] deg, |beta| <= 30 deg).  When no exact solution exists
inside those limits (below stall speed, beyond the thrust or elevator limits) a
:class:`~ppc_flight.errors.PPCInputError` says so instead of returning a meaningless point.

Example
-------
>>> from ppc_flight.aircraft import stevens_lewis as sl
>>> from ppc_flight.aircraft.trim import trim_level
>>> t = trim_level(502.0, 0.0, xcg=0.35)     # book Table 3.6-3: 0.1385, -0.7588 deg
>>> round(float(t.u[sl.THROTTLE]), 4), round(float(t.u[sl.ELEVATOR]), 4)
(0.1385, -0.7588)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ppc_flight.errors import PPCInputError
from ppc_flight.aircraft import stevens_lewis as sl

_RESIDUAL_IDX = np.array([sl.VT, sl.ALPHA, sl.BETA, sl.P, sl.Q, sl.R])
_Z_LO = np.array([sl.U_MIN[0], sl.U_MIN[1], math.radians(-10.0), sl.U_MIN[2], sl.U_MIN[3],
                  math.radians(-30.0)])
_Z_HI = np.array([sl.U_MAX[0], sl.U_MAX[1], math.radians(45.0), sl.U_MAX[2], sl.U_MAX[3],
                  math.radians(30.0)])
_ALPHA_STARTS_RAD = (0.05, 0.15, 0.3, 0.5)
#: A trim is accepted when every residual (ft/s^2, rad/s, rad/s^2) is below this.
RESIDUAL_TOL = 1e-7


@dataclass(frozen=True)
class TrimResult:
    """A trim point: state ``x`` (13,), controls ``u`` (4,), and ``residual`` (6,) =
    ``[VTdot, alphadot, betadot, Pdot, Qdot, Rdot]`` there (ft/s^2, rad/s, rad/s^2)."""

    x: np.ndarray
    u: np.ndarray
    residual: np.ndarray
    xcg: float


def _climb_theta(alpha, beta, phi, gamma):
    a = math.cos(alpha) * math.cos(beta)
    b = math.sin(phi) * math.sin(beta) + math.cos(phi) * math.sin(alpha) * math.cos(beta)
    sg = math.sin(gamma)
    return math.atan((a * b + sg * math.sqrt(max(a * a - sg * sg + b * b, 0.0))) / (a * a - sg * sg))


def _turn_phi(alpha, beta, gamma, g_turn):
    if g_turn == 0.0:
        return 0.0
    a = 1.0 - g_turn * math.tan(alpha) * math.sin(beta)
    b = math.sin(gamma) / math.cos(beta)
    c = 1.0 + g_turn ** 2 * math.cos(beta) ** 2
    ta = math.tan(alpha)
    num = (a - b * b) + b * ta * math.sqrt(max(c * (1.0 - b * b) + (g_turn * math.sin(beta)) ** 2, 0.0))
    return math.atan(g_turn * math.cos(beta) / math.cos(alpha) * num
                     / (a * a - b * b * (1.0 + c * ta * ta)))


def _state(z, vt, h, gamma, turn_rate, pull_rate, g):
    thr, _, alpha, _, _, beta = z
    phi = _turn_phi(alpha, beta, gamma, turn_rate * vt / g)
    theta = _climb_theta(alpha, beta, phi, gamma)
    x = np.zeros(sl.NX)
    x[sl.VT], x[sl.ALPHA], x[sl.BETA], x[sl.PHI], x[sl.THETA] = vt, alpha, beta, phi, theta
    x[sl.P] = -turn_rate * math.sin(theta)
    x[sl.Q] = turn_rate * math.sin(phi) * math.cos(theta) + pull_rate
    x[sl.R] = turn_rate * math.cos(phi) * math.cos(theta)
    x[sl.H] = h
    x[sl.POW] = sl.tgear(thr)
    return x


def _check(name, value, lo, hi, unit):
    if not (math.isfinite(value) and lo <= value <= hi):
        raise PPCInputError(f"{name} = {value!r} is out of range: allowed [{lo}, {hi}] {unit}")


def _trim(vt_fps, h_ft, xcg, gamma_deg, turn_rate_rps, pull_rate_rps, params, what):
    _check("vt_fps", vt_fps, 50.0, 2500.0, "ft/s")
    _check("h_ft", h_ft, -1000.0, 50000.0, "ft")
    _check("gamma_deg", gamma_deg, -60.0, 60.0, "deg")
    _check("turn_rate_rps", turn_rate_rps, -1.0, 1.0, "rad/s")
    _check("pull_rate_rps", pull_rate_rps, -1.0, 1.0, "rad/s")
    model_params = sl.F16Params() if params is None else params
    xcg = model_params.xcg if xcg is None else float(xcg)
    _check("xcg", xcg, 0.1, 0.6, "(fraction of chord)")
    gamma = math.radians(gamma_deg)
    g = model_params.g_fps2

    def residual(z):
        x = _state(z, vt_fps, h_ft, gamma, turn_rate_rps, pull_rate_rps, g)
        u = np.array([z[0], z[1], z[3], z[4]])
        return sl.derivative(x, u, xcg=xcg, params=params)[_RESIDUAL_IDX]

    best = None
    for alpha0 in _ALPHA_STARTS_RAD:
        z0 = np.array([0.3, 0.0, alpha0, 0.0, 0.0, 0.0])
        sol = least_squares(residual, z0, bounds=(_Z_LO, _Z_HI), method="trf",
                            xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=400)
        err = float(np.max(np.abs(sol.fun)))
        if best is None or err < best[0]:
            best = (err, sol.x)
        if err < RESIDUAL_TOL:
            break
    err, z = best
    if not err < RESIDUAL_TOL:
        names = ("throttle", "elevator_deg", "alpha_rad", "aileron_deg", "rudder_deg", "beta_rad")
        at_limit = [n for n, v, lo, hi in zip(names, z, _Z_LO, _Z_HI)
                    if abs(v - lo) < 1e-6 * (hi - lo) or abs(v - hi) < 1e-6 * (hi - lo)]
        raise PPCInputError(
            f"no {what} trim exists at vt_fps={vt_fps}, h_ft={h_ft}, gamma_deg={gamma_deg}, "
            f"xcg={xcg}: best residual {err:.3g} (limit {RESIDUAL_TOL}); at limits: "
            f"{', '.join(at_limit) or 'none'} (below stall speed, or beyond thrust/control limits)")
    x = _state(z, vt_fps, h_ft, gamma, turn_rate_rps, pull_rate_rps, g)
    u = np.array([z[0], z[1], z[3], z[4]])
    return TrimResult(x=x, u=u, residual=residual(z), xcg=xcg)


def trim_level(vt_fps: float, h_ft: float, xcg: float | None = None, gamma_deg: float = 0.0,
               params: sl.F16Params | None = None) -> TrimResult:
    """Steady wings-level flight at airspeed ``vt_fps`` (ft/s), altitude ``h_ft`` (ft) and
    flight-path angle ``gamma_deg`` (climb positive); ``xcg`` overrides ``params.xcg``."""
    return _trim(vt_fps, h_ft, xcg, gamma_deg, 0.0, 0.0, params, "level-flight")


def trim_turn(vt_fps: float, h_ft: float, turn_rate_rps: float, xcg: float | None = None,
              gamma_deg: float = 0.0, params: sl.F16Params | None = None) -> TrimResult:
    """Steady coordinated turn at turn rate ``turn_rate_rps`` (psidot, rad/s, right positive)."""
    return _trim(vt_fps, h_ft, xcg, gamma_deg, turn_rate_rps, 0.0, params, "coordinated-turn")


def trim_pullup(vt_fps: float, h_ft: float, pull_rate_rps: float, xcg: float | None = None,
                gamma_deg: float = 0.0, params: sl.F16Params | None = None) -> TrimResult:
    """Instantaneous wings-level pull-up at pitch rate ``pull_rate_rps`` (Q = thetadot, rad/s):
    all of VT, alpha, beta, P, Q, R momentarily constant."""
    return _trim(vt_fps, h_ft, xcg, gamma_deg, 0.0, pull_rate_rps, params, "pull-up")
