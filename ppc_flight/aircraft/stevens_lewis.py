"""The Stevens-Lewis nonlinear 6-DOF F-16 model, batched and compiled with numba.

Stevens & Lewis, *Aircraft Control and Simulation*, 2nd ed. (2003), section 3.5 and Appendix A
(the ``F16`` subroutine): flat-earth rigid-body equations with the force equations in wind-axis
form for VT, alpha, beta, the TP-1538 aerodynamic tables of :mod:`ppc_flight.aircraft.tables`, a
first-order power lag on the engine and the thrust tables over altitude x Mach.  Verified against
the book's state-derivative check case (Table 3.5-2) and its trims (section 3.6; the trim
functions live in :mod:`ppc_flight.aircraft.trim`).

State ``x`` (13,) or (B, 13), indices named below::

    VT ft/s, ALPHA rad, BETA rad, PHI rad, THETA rad, PSI rad, P rad/s, Q rad/s, R rad/s,
    PN ft (north), PE ft (east), H ft (altitude, positive up), POW (engine power level 0-100)

Input ``u`` (4,) or (B, 4): ``THROTTLE`` 0-1, ``ELEVATOR`` deg, ``AILERON`` deg, ``RUDDER`` deg,
limits ``U_MIN`` / ``U_MAX`` (book: +-25, +-21.5, +-30 deg).

Equations (body velocities ``u = VT cos a cos b``, ``v = VT sin b``, ``w = VT sin a cos b``)::

    udot = r v - q w - g sin(theta) + (qbar S CX + T)/m
    vdot = p w - r u + g cos(theta) sin(phi) + qbar S CY/m
    wdot = q u - p v + g cos(theta) cos(phi) + qbar S CZ/m
    VTdot = (u udot + v vdot + w wdot)/VT,  alphadot = (u wdot - w udot)/(u^2 + w^2),
    betadot = (VT vdot - v VTdot) cos(b)/(u^2 + w^2)
    pdot = (c1 r + c2 p + c4 he) q + qbar S b (c3 Cl + c4 Cn)
    qdot = (c5 p - c7 he) r + c6 (r^2 - p^2) + c7 qbar S cbar Cm
    rdot = (c8 p - c2 r + c9 he) q + qbar S b (c4 Cl + c9 Cn)

with the inertia constants ``c1 .. c9`` of the book's ``F16`` subroutine (``F16Params``; the
book prints them rounded, and Table 3.5-2 is reproduced only with the rounded values; see
:func:`inertia_constants` for other inertias), the Euler-angle kinematics and the navigation
equations (``H`` positive up, as the book's table prints it).  The cg enters
as ``Cm += CZ (xcg_ref - xcg)`` and ``Cn -= CY (xcg_ref - xcg) cbar/b``.

Air data (book ``ADC``): ``T = 519 (1 - 0.703e-5 h)`` deg R (390 above 35,000 ft),
``rho = 2.377e-3 (1 - 0.703e-5 h)^4.14`` slug/ft^3, ``Mach = VT/sqrt(1.4 * 1716.3 T)``.
Engine: throttle gearing ``TGEAR`` (64.94 thr below 0.77, else 217.38 thr - 117.38), power lag
``POWdot = (P_c - POW)/tau`` with the book's afterburner logic (``PDOT``, ``RTAU``).

Example
-------
>>> import numpy as np
>>> from ppc_flight.aircraft import stevens_lewis as sl
>>> x = np.array([500, 0.5, -0.2, -1, 1, -1, 0.7, -0.8, 0.9, 1000, 900, 10000, 90.0])
>>> u = np.array([0.9, 20.0, -15.0, -20.0])
>>> round(float(sl.derivative(x, u, xcg=0.4)[sl.VT]), 4)    # Table 3.5-2: -75.23724
-75.2372

Performance notes: one derivative is a single call of :func:`xdot_row`, an ``@njit`` function
on 1-D arrays that other numba kernels may call directly (``xdot_row(x, u, model, out)``, with
``model = model_vector(params)``); :func:`rk4_step` likewise.  All tables and parameters travel in
the one float64 array ``model`` (not as numba globals, so the on-disk cache can never hold stale
tables).  :func:`simulate` runs a whole batch of sample-and-hold rollouts in one compiled call.

Why one module of this length: it is one model -- the book's equations of Section 2.5 and the F-16
model of Section 3.5 (the tables are in :mod:`ppc_flight.aircraft.tables`) -- whose pieces numba
inlines into one another, checked as a whole against the book's check case (Table 3.5-2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ppc_flight.util.validation import param, validate
from ppc_flight.errors import PPCInputError
from ppc_flight.aircraft import tables as tb
from ppc_flight.util.jit import kernel

# ----------------------------------------------------------------------------- indices, limits
VT, ALPHA, BETA, PHI, THETA, PSI, P, Q, R, PN, PE, H, POW = range(13)
NX = 13
STATE_NAMES = ("vt_fps", "alpha_rad", "beta_rad", "phi_rad", "theta_rad", "psi_rad", "p_radps",
               "q_radps", "r_radps", "pn_ft", "pe_ft", "h_ft", "pow")
THROTTLE, ELEVATOR, AILERON, RUDDER = range(4)
NU = 4
INPUT_NAMES = ("throttle", "elevator_deg", "aileron_deg", "rudder_deg")
#: Lower / upper input limits (book): throttle 0-1, elevator +-25, aileron +-21.5, rudder +-30 deg.
U_MIN = np.array([0.0, -25.0, -21.5, -30.0])
U_MAX = np.array([1.0, 25.0, 21.5, 30.0])

G_FPS2 = 32.17  # the book's gravitational acceleration, ft/s^2
#: The book's inertias Jx, Jy, Jz, Jxz, slug ft^2.
BOOK_INERTIA_SLUGFT2 = (9496.0, 55814.0, 63100.0, 982.0)
#: c1 .. c9 as printed in the book's F16 subroutine (the inertias above rounded to 4 digits,
#: c1 to 3).  Table 3.5-2 needs these: the exact values move qdot by 6.5e-5 relative.
BOOK_INERTIA_CONSTANTS = (-0.770, 0.02755, 1.055e-4, 1.642e-6, 0.9604, 1.759e-2, 1.792e-5,
                          -0.7336, 1.587e-5)


def inertia_constants(jx: float, jy: float, jz: float, jxz: float) -> tuple[float, ...]:
    """Exact c1 .. c9 of the moment equations of the book's ``F16`` subroutine.

    With ``G = Jx Jz - Jxz^2`` (slug ft^2): c1 = ((Jy - Jz) Jz - Jxz^2)/G, c2 = (Jx - Jy + Jz) Jxz/G,
    c3 = Jz/G, c4 = Jxz/G, c5 = (Jz - Jx)/Jy, c6 = Jxz/Jy, c7 = 1/Jy,
    c8 = (Jx (Jx - Jy) + Jxz^2)/G, c9 = Jx/G."""
    gam = jx * jz - jxz * jxz
    if not gam > 0.0 or not jy > 0.0:
        raise PPCInputError(f"inertias Jx={jx}, Jy={jy}, Jz={jz}, Jxz={jxz} are not positive "
                            f"definite (need Jy > 0 and Jx Jz > Jxz^2)")
    return (((jy - jz) * jz - jxz * jxz) / gam, (jx - jy + jz) * jxz / gam, jz / gam, jxz / gam,
            (jz - jx) / jy, jxz / jy, 1.0 / jy, (jx * (jx - jy) + jxz * jxz) / gam, jx / gam)


@dataclass(frozen=True)
class F16Params:
    """Mass, inertia, geometry and cg of the Stevens-Lewis F-16 (book values by default).

    The default weight is ``g / rm`` with the book's ``rm = 1/mass = 1.57e-3`` (20,490 lb): the
    value that reproduces the Table 3.5-2 check case (the text's "25,000 lb" does not).  The
    inertia enters through the nine constants ``c1 .. c9``; build them from other inertias with
    ``F16Params(inertia_constants=inertia_constants(jx, jy, jz, jxz))``.
    """

    weight_lb: float = param(G_FPS2 / 1.57e-3, lo=5000.0, hi=60000.0, doc="aircraft weight, lb")
    xcg: float = param(0.35, lo=0.1, hi=0.6, doc="cg position, fraction of the mean chord")
    inertia_constants: tuple[float, ...] = param(BOOK_INERTIA_CONSTANTS, lo=-10.0, hi=10.0,
                                                 doc="c1 .. c9 of the moment equations")
    engine_momentum_slugft2ps: float = param(160.0, lo=0.0, hi=1e4,
                                             doc="engine angular momentum he, slug ft^2/s")
    wing_area_ft2: float = param(300.0, lo=0.0, lo_open=True, doc="wing area S, ft^2")
    span_ft: float = param(30.0, lo=0.0, lo_open=True, doc="wing span b, ft")
    chord_ft: float = param(11.32, lo=0.0, lo_open=True, doc="mean aerodynamic chord, ft")
    xcg_ref: float = param(0.35, lo=0.0, hi=1.0,
                           doc="moment reference of the tables, fraction of chord")
    g_fps2: float = param(G_FPS2, lo=0.0, lo_open=True, doc="gravitational acceleration, ft/s^2")

    def __post_init__(self):
        validate(self)
        if len(self.inertia_constants) != 9:
            raise PPCInputError(f"inertia_constants must have 9 entries (c1 .. c9), got "
                                f"{len(self.inertia_constants)}")


# ----------------------------------------------------------------------------- packed model data
# model[0:17] are scalars, then the tables in this order (lengths fixed by the book's grids).
_RM, _XCG, _XCGR, _S, _B, _CBAR, _HE, _G = range(8)
_C1 = 8  # c1 .. c9 at 8 .. 16
_O_CX = 17
_O_CZ = _O_CX + 60
_O_CM = _O_CZ + 12
_O_CL = _O_CM + 60
_O_CN = _O_CL + 84
_O_DLDA = _O_CN + 84
_O_DLDR = _O_DLDA + 84
_O_DNDA = _O_DLDR + 84
_O_DNDR = _O_DNDA + 84
_O_DAMP = _O_DNDR + 84
_O_TIDL = _O_DAMP + 108
_O_TMIL = _O_TIDL + 36
_O_TMAX = _O_TMIL + 36
MODEL_SIZE = _O_TMAX + 36

_TABLES = (tb.CX, tb.CZ, tb.CM, tb.CL, tb.CN, tb.DLDA, tb.DLDR, tb.DNDA, tb.DNDR, tb.DAMP,
           tb.THRUST_IDLE, tb.THRUST_MIL, tb.THRUST_MAX)
assert 17 + sum(t.size for t in _TABLES) == MODEL_SIZE, "table shapes differ from the book's grids"


@lru_cache(maxsize=64)
def _model_vector_cached(params: F16Params) -> np.ndarray:
    c = list(params.inertia_constants)
    head = [params.g_fps2 / params.weight_lb, params.xcg, params.xcg_ref, params.wing_area_ft2,
            params.span_ft, params.chord_ft, params.engine_momentum_slugft2ps, params.g_fps2] + c
    m = np.concatenate([np.array(head)] + [np.ascontiguousarray(t, dtype=np.float64).ravel()
                                           for t in _TABLES])
    m.setflags(write=False)
    return m


def model_vector(params: F16Params | None = None, xcg: float | None = None) -> np.ndarray:
    """The packed float64 ``(MODEL_SIZE,)`` array (parameters, inertia constants, all tables)
    that the compiled kernels take; ``xcg`` overrides ``params.xcg``.  Read-only, cached."""
    params = F16Params() if params is None else params
    if xcg is not None and xcg != params.xcg:
        params = replace(params, xcg=float(xcg))
    return _model_vector_cached(params)


# ----------------------------------------------------------------------------- scalar pieces
@kernel(inline="always")
def _index(s, lo, hi):
    """Cell index in [lo, hi] and fraction (may leave [0, 1] at the edges: extrapolation)."""
    k = math.floor(s)
    if k < lo:
        k = lo
    elif k > hi:
        k = hi
    return int(k), s - k


@kernel(inline="always")
def _bilinear(m, off, ncol, i, fi, j, fj):
    """Bilinear value of the row-major table at ``m[off:]`` with ``ncol`` columns, cell (i, j)."""
    a = off + i * ncol + j
    t = m[a]
    v = t + fi * (m[a + ncol] - t)
    t = m[a + 1]
    w = t + fi * (m[a + ncol + 1] - t)
    return v + fj * (w - v)


class Atmosphere(NamedTuple):
    """The book's atmosphere (``ADC``) at one altitude: ``h_ft`` (ft), ``sound_fps`` (speed of
    sound, ft/s) and ``density`` (slug/ft^3).  Built by :func:`atmosphere`; a rollout that holds
    the atmosphere at one altitude builds it once instead of once per derivative (its power and
    square root: a rollout about 1.03x faster)."""

    h_ft: float
    sound_fps: float
    density: float


@kernel
def atmosphere(h_ft):
    """The :class:`Atmosphere` at altitude ``h_ft`` (ft); NaN fields for a NaN altitude."""
    tfac = 1.0 - 0.703e-5 * h_ft
    temp = 390.0 if h_ft >= 35000.0 else 519.0 * tfac
    return Atmosphere(h_ft, math.sqrt(1.4 * 1716.3 * temp), 2.377e-3 * tfac ** 4.14)


@kernel(inline="always")
def _mach_and_qbar(vt_fps, air):
    """Mach number and dynamic pressure (lb/ft^2) at airspeed ``vt_fps`` in the
    :class:`Atmosphere` ``air``."""
    return vt_fps / air.sound_fps, 0.5 * air.density * vt_fps * vt_fps


@kernel
def air_data(vt_fps, h_ft):
    """Mach number and dynamic pressure (lb/ft^2) of the book's atmosphere (``ADC``)."""
    return _mach_and_qbar(vt_fps, atmosphere(h_ft))


@kernel
def tgear(throttle):
    """Commanded power level (0-100) for a throttle setting 0-1 (book ``TGEAR``)."""
    if throttle <= 0.77:
        return 64.94 * throttle
    return 217.38 * throttle - 117.38


def tgear_inverse(power):
    """The throttle setting whose :func:`tgear` is ``power`` (0-100), split at power 50 (the book's
    two pieces meet there to within 0.004)."""
    return power / 64.94 if power <= 50.0 else (power + 117.38) / 217.38


@kernel
def power_rate(pow_actual, pow_command):
    """Power-level derivative (1/s) with the book's afterburner logic (``PDOT``, ``RTAU``)."""
    if pow_command >= 50.0:
        if pow_actual >= 50.0:
            target = pow_command
            rate = 5.0
        else:
            target = 60.0
            dp = target - pow_actual
            rate = 1.0 if dp <= 25.0 else (0.1 if dp >= 50.0 else 1.9 - 0.036 * dp)
    else:
        if pow_actual >= 50.0:
            target = 40.0
            rate = 5.0
        else:
            target = pow_command
            dp = target - pow_actual
            rate = 1.0 if dp <= 25.0 else (0.1 if dp >= 50.0 else 1.9 - 0.036 * dp)
    return rate * (target - pow_actual)


@kernel
def thrust(pow_level, h_ft, mach, model):
    """Engine thrust (lbf) for power level 0-100 from the idle/mil/max tables (book ``THRUST``)."""
    i, fh = _index(1e-4 * h_ft, 0, 4)
    j, fm = _index(5.0 * mach, 0, 4)
    tmil = _bilinear(model, _O_TMIL, 6, i, fh, j, fm)
    if pow_level < 50.0:
        tidl = _bilinear(model, _O_TIDL, 6, i, fh, j, fm)
        return tidl + (tmil - tidl) * pow_level * 0.02
    tmax = _bilinear(model, _O_TMAX, 6, i, fh, j, fm)
    return tmil + (tmax - tmil) * (pow_level - 50.0) * 0.02


# ----------------------------------------------------------------------------- the derivative
@kernel(inline="always")
def xdot_row(x, u, model, out, atm=None, bias=None):
    """State derivative of one row: ``x`` (13,), ``u`` (4,), ``model`` from :func:`model_vector`;
    writes ``out`` (13,) (which may not alias ``x``).  ``atm``, an :class:`Atmosphere`, if given,
    replaces the atmosphere at ``x``'s own altitude, in the air data and the engine (the only
    places h enters; ``atmosphere(nan)`` or None: ``x``'s own).
    ``bias`` (7,), if given, corrects the model by unmodelled terms: ``bias[0]`` is added to
    ``udot`` (body-x specific force, ft/s^2: thrust minus drag), ``bias[1] + bias[2] alpha`` to
    ``-wdot`` (upward body-z specific force, ft/s^2, and its slope per rad of alpha: lift),
    ``bias[3] + bias[4] alpha`` to ``qdot`` (pitching acceleration rad/s^2 and its slope per rad
    of alpha: pitch stiffness), the engine's power rate is multiplied by ``bias[5]`` (spool
    speed factor) and ``bias[6] p`` is added to ``pdot`` (roll damping, 1/s); the forces enter VTdot,
    alphadot, betadot through the force equations.
    Callable from other numba kernels, into which numba inlines it (``inline="always"``): a
    compiled function that calls another one taking arrays increments and decrements the
    reference count of each array around the call (atomic operations, about 20 per RK4 step,
    14 % of the planner's time); inlined, :func:`rk4_step` calls nothing and numba removes them
    all.  The same operations, so the same numbers."""
    vt = x[VT]
    alpha = x[ALPHA] * 57.29577951308232
    beta = x[BETA] * 57.29577951308232
    phi = x[PHI]
    theta = x[THETA]
    psi = x[PSI]
    p = x[P]
    q = x[Q]
    r = x[R]
    el = u[ELEVATOR]
    dail = u[AILERON] / 20.0
    drdr = u[RUDDER] / 30.0
    rm = model[_RM]
    xcg = model[_XCG]
    s = model[_S]
    b = model[_B]
    cbar = model[_CBAR]
    he = model[_HE]
    g = model[_G]

    if atm is None:
        air = atmosphere(x[H])
    elif atm.h_ft != atm.h_ft:
        air = atmosphere(x[H])
    else:
        air = atm
    mach, qbar = _mach_and_qbar(vt, air)
    out[POW] = power_rate(x[POW], tgear(u[THROTTLE]))
    if bias is not None:
        out[POW] *= bias[5]
    thr = thrust(x[POW], air.h_ft, mach, model)

    # aerodynamic coefficients: one alpha cell for every table
    ka, fa = _index(0.2 * alpha + 2.0, 0, 10)
    ke, fe = _index(el / 12.0 + 2.0, 0, 3)
    kb, fb = _index(0.2 * abs(beta), 0, 5)
    ks, fs = _index(0.1 * beta + 3.0, 0, 5)
    sgn = 1.0 if beta > 0.0 else (-1.0 if beta < 0.0 else 0.0)
    cxt = _bilinear(model, _O_CX, 5, ka, fa, ke, fe)
    cyt = -0.02 * beta + 0.021 * dail + 0.086 * drdr
    cz0 = model[_O_CZ + ka] + fa * (model[_O_CZ + ka + 1] - model[_O_CZ + ka])
    czt = cz0 * (1.0 - (beta / 57.3) ** 2) - 0.19 * (el / 25.0)
    clt = (sgn * _bilinear(model, _O_CL, 7, ka, fa, kb, fb)
           + _bilinear(model, _O_DLDA, 7, ka, fa, ks, fs) * dail
           + _bilinear(model, _O_DLDR, 7, ka, fa, ks, fs) * drdr)
    cmt = _bilinear(model, _O_CM, 5, ka, fa, ke, fe)
    cnt = (sgn * _bilinear(model, _O_CN, 7, ka, fa, kb, fb)
           + _bilinear(model, _O_DNDA, 7, ka, fa, ks, fs) * dail
           + _bilinear(model, _O_DNDR, 7, ka, fa, ks, fs) * drdr)

    # damping (DAMP columns CXq CYr CYp CZq Clr Clp Cmq Cnr Cnp)
    d0 = _O_DAMP + ka * 9
    tvt = 0.5 / vt
    b2v = b * tvt
    cq = cbar * q * tvt
    dxcg = model[_XCGR] - xcg
    cxt += cq * (model[d0] + fa * (model[d0 + 9] - model[d0]))
    cyt += b2v * ((model[d0 + 1] + fa * (model[d0 + 10] - model[d0 + 1])) * r
                  + (model[d0 + 2] + fa * (model[d0 + 11] - model[d0 + 2])) * p)
    czt += cq * (model[d0 + 3] + fa * (model[d0 + 12] - model[d0 + 3]))
    clt += b2v * ((model[d0 + 4] + fa * (model[d0 + 13] - model[d0 + 4])) * r
                  + (model[d0 + 5] + fa * (model[d0 + 14] - model[d0 + 5])) * p)
    cmt += cq * (model[d0 + 6] + fa * (model[d0 + 15] - model[d0 + 6])) + czt * dxcg
    cnt += (b2v * ((model[d0 + 7] + fa * (model[d0 + 16] - model[d0 + 7])) * r
                   + (model[d0 + 8] + fa * (model[d0 + 17] - model[d0 + 8])) * p)
            - cyt * dxcg * cbar / b)

    # force equations
    sa = math.sin(x[ALPHA])
    ca = math.cos(x[ALPHA])
    sb = math.sin(x[BETA])
    cb = math.cos(x[BETA])
    uu = vt * ca * cb
    vv = vt * sb
    ww = vt * sa * cb
    sth = math.sin(theta)
    cth = math.cos(theta)
    sph = math.sin(phi)
    cph = math.cos(phi)
    sps = math.sin(psi)
    cps = math.cos(psi)
    qs = qbar * s
    qsb = qs * b
    gcth = g * cth
    udot = r * vv - q * ww - g * sth + rm * (qs * cxt + thr)
    vdot = p * ww - r * uu + gcth * sph + rm * qs * cyt
    wdot = q * uu - p * vv + gcth * cph + rm * qs * czt
    if bias is not None:
        udot += bias[0]
        wdot -= bias[1] + bias[2] * x[ALPHA]
    dum = uu * uu + ww * ww
    vtdot = (uu * udot + vv * vdot + ww * wdot) / vt
    out[VT] = vtdot
    out[ALPHA] = (uu * wdot - ww * udot) / dum
    out[BETA] = (vt * vdot - vv * vtdot) * cb / dum

    # kinematics
    qsph = q * sph
    psidot = (qsph + r * cph) / cth
    out[PHI] = p + sth * psidot
    out[THETA] = q * cph - r * sph
    out[PSI] = psidot

    # moments
    c1 = model[_C1]
    c2 = model[_C1 + 1]
    c3 = model[_C1 + 2]
    c4 = model[_C1 + 3]
    c5 = model[_C1 + 4]
    c6 = model[_C1 + 5]
    c7 = model[_C1 + 6]
    c8 = model[_C1 + 7]
    c9 = model[_C1 + 8]
    out[P] = (c2 * p + c1 * r + c4 * he) * q + qsb * (c3 * clt + c4 * cnt)
    if bias is not None:
        out[P] += bias[6] * p
    out[Q] = (c5 * p - c7 * he) * r + c6 * (r * r - p * p) + qs * cbar * c7 * cmt
    if bias is not None:
        out[Q] += bias[3] + bias[4] * x[ALPHA]
    out[R] = (c8 * p - c2 * r + c9 * he) * q + qsb * (c4 * clt + c9 * cnt)

    # navigation (north, east, altitude up)
    t1 = sph * cps
    t2 = cph * sth
    t3 = sph * sps
    out[PN] = uu * cth * cps + vv * (t1 * sth - cph * sps) + ww * (t2 * cps + t3)
    out[PE] = uu * cth * sps + vv * (t3 * sth + cph * cps) + ww * (t2 * sps - t1)
    out[H] = uu * sth - vv * sph * cth - ww * cph * cth


@kernel
def _xdot_batch(x, u, model, out):
    for i in range(x.shape[0]):
        xdot_row(x[i], u[i], model, out[i])


@kernel
def rk4_step(x, u, model, dt, out, work, atm=None, bias=None):
    """One classical RK4 step of length ``dt`` s with ``u`` held: ``x`` (13,) -> ``out`` (13,)
    (``out`` may be ``x``).  ``work`` is (5, 13) scratch; ``atm`` and ``bias`` as in
    :func:`xdot_row`.
    Callable from other numba kernels."""
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xt = work[4]
    xdot_row(x, u, model, k1, atm, bias)
    for j in range(NX):
        xt[j] = x[j] + 0.5 * dt * k1[j]
    xdot_row(xt, u, model, k2, atm, bias)
    for j in range(NX):
        xt[j] = x[j] + 0.5 * dt * k2[j]
    xdot_row(xt, u, model, k3, atm, bias)
    for j in range(NX):
        xt[j] = x[j] + dt * k3[j]
    xdot_row(xt, u, model, k4, atm, bias)
    h6 = dt / 6.0
    for j in range(NX):
        out[j] = x[j] + h6 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])


@kernel
def rollout_into(x0, u, model, dt, steps_per_control, every_step, u_min, u_max, out):
    """Sample-and-hold RK4 rollouts of a batch: ``x0`` (B, 13), ``u`` (B, N, 4) (saturated to
    ``[u_min, u_max]``), into ``out`` of shape (B, N+1, 13) (control instants) or
    (B, N*steps_per_control + 1, 13) (every model step); ``out[:, 0]`` is ``x0``."""
    nb = u.shape[0]
    nc = u.shape[1]
    work = np.empty((5, NX))
    xc = np.empty(NX)
    uc = np.empty(NU)
    for ib in range(nb):
        for j in range(NX):
            xc[j] = x0[ib, j]
            out[ib, 0, j] = xc[j]
        k = 1
        for n in range(nc):
            for j in range(NU):
                uc[j] = min(max(u[ib, n, j], u_min[j]), u_max[j])
            for _ in range(steps_per_control):
                rk4_step(xc, uc, model, dt, xc, work)
                if every_step:
                    for j in range(NX):
                        out[ib, k, j] = xc[j]
                    k += 1
            if not every_step:
                for j in range(NX):
                    out[ib, n + 1, j] = xc[j]


# ----------------------------------------------------------------------------- public API
def _as_rows(a: np.ndarray | list, width: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape[-1:] != (width,) or a.ndim > 2:
        raise PPCInputError(f"{name} must have shape ({width},) or (B, {width}), got {a.shape}")
    return a


def derivative(x, u, xcg: float | None = None, params: F16Params | None = None) -> np.ndarray:
    """State derivative ``xdot`` of the F-16 (Stevens & Lewis ``F16`` subroutine).

    ``x`` is (13,) or (B, 13) (indices VT .. POW), ``u`` is (4,) or (B, 4) (a single row of
    ``u`` is used for every row of ``x``); returns ``xdot`` with the shape of ``x``.  ``xcg``
    (fraction of the chord) overrides ``params.xcg`` (default 0.35).  Controls are used as given
    (no saturation).
    """
    x = _as_rows(x, NX, "x")
    u = _as_rows(u, NU, "u")
    xb = x.reshape(-1, NX)
    ub = np.broadcast_to(u.reshape(-1, NU), (xb.shape[0], NU)) if u.ndim == 1 else u
    if ub.shape[0] != xb.shape[0]:
        raise PPCInputError(f"u has {ub.shape[0]} rows but x has {xb.shape[0]}")
    out = np.empty_like(xb)
    _xdot_batch(xb, np.ascontiguousarray(ub), model_vector(params, xcg), out)
    return out.reshape(x.shape)


def simulate(x0, u, dt: float = 0.02, steps_per_control: int = 16, xcg: float | None = None,
             params: F16Params | None = None, every_step: bool = False) -> np.ndarray:
    """Fixed-step RK4 rollouts with sample-and-hold controls, one compiled call for the batch.

    ``x0`` (B, 13) and ``u`` (B, N, 4) (or unbatched (13,) and (N, 4)); control ``u[:, n]`` is
    saturated to ``[U_MIN, U_MAX]`` and held for ``steps_per_control`` RK4 steps of ``dt`` s
    (defaults: 0.02 s x 16 = 0.32 s per interval).  Returns the states at the control instants,
    (B, N+1, 13), or with ``every_step=True`` at every model step, (B, N*steps_per_control+1, 13);
    index 0 is ``x0``.
    """
    x0 = _as_rows(x0, NX, "x0")
    u = np.ascontiguousarray(u, dtype=np.float64)
    single = x0.ndim == 1
    if single:
        x0, u = x0[None], u[None]
    if u.ndim != 3 or u.shape[2] != NU or u.shape[0] != x0.shape[0]:
        raise PPCInputError(f"u must have shape (B, N, {NU}) with B = {x0.shape[0]} rows of x0, "
                            f"got {u.shape}")
    if not (dt > 0.0 and math.isfinite(dt)):
        raise PPCInputError(f"dt = {dt!r} must be a positive number of seconds")
    if int(steps_per_control) < 1:
        raise PPCInputError(f"steps_per_control = {steps_per_control!r} must be >= 1")
    n_out = u.shape[1] * int(steps_per_control) + 1 if every_step else u.shape[1] + 1
    out = np.empty((x0.shape[0], n_out, NX))
    rollout_into(x0, u, model_vector(params, xcg), float(dt), int(steps_per_control),
                 bool(every_step), U_MIN, U_MAX, out)
    return out[0] if single else out
