"""Generate ``aircraft/f16sl/``: the Stevens-Lewis F-16 as a JSBSim aircraft.

The aircraft is the book's model (:mod:`ppc_flight.aircraft.stevens_lewis`, tables of
:mod:`ppc_flight.aircraft.tables`) written as JSBSim data, so that the planner's model can be flown by
JSBSim's own equations of motion (WGS84, rotating earth) as a zero-mismatch reference:

* **metrics / mass:** S = 300 ft^2, b = 30 ft, cbar = 11.32 ft; mass ``1/rm`` (JSBSim weight =
  mass x 32.174 lb/slug) of :class:`~ppc_flight.aircraft.stevens_lewis.F16Params`, the book's Jx, Jy,
  Jz, Jxz (``BOOK_INERTIA_SLUGFT2``; the book's printed c1..c9 are these rounded to 4 digits).
  JSBSim's ``ixz`` (with ``negated_crossproduct_inertia``) is the book's ``-Jxz``, as in JSBSim's
  stock f16: with ``+Jxz`` a 5 deg aileron doublet from trim drifts 12 ft/s in VT from the book
  model, with ``-Jxz`` 0.3 ft/s.  The CG, the
  aerodynamic reference point and the thrust line all sit at the structural origin; the book's cg
  shift enters the coefficients as ``Cm += CZ (xcg_ref - xcg)`` and
  ``Cn -= CY (xcg_ref - xcg) cbar/b``.
* **air data:** the book's atmosphere (``ADC``): ``rho = 2.377e-3 (1 - 0.703e-5 h)^4.14``,
  ``T = 519 (1 - 0.703e-5 h)`` (390 R from 35,000 ft), ``qbar = rho VT^2 / 2``,
  ``Mach = VT / sqrt(1.4 x 1716.3 T)``, with JSBSim's true airspeed and altitude above sea level.
* **aerodynamics:** body-axis X, Y, Z forces and roll, pitch, yaw moments built exactly as the
  book's ``F16`` subroutine (CX(alpha, el), CZ(alpha) (1 - (beta/57.3)^2) - 0.19 el/25, CY, Cl, Cm,
  Cn with DLDA/DLDR/DNDA/DNDR and DAMP).  JSBSim tables clamp at their edges where the book
  extrapolates linearly, so every table gets one extra breakpoint beyond each edge, filled by that
  linear extrapolation (exact within the extended range: alpha -20..55 deg, el +-36 deg,
  beta +-40 deg, altitude -10,000..60,000 ft, Mach 0..1.2).  The odd ``Cl(alpha, |beta|)``,
  ``Cn(alpha, |beta|)`` tables are written as full tables over beta (``sign(beta) CL(|beta|)``).
* **engine:** a JSBSim system holds the power level ``pow`` (book ``PDOT``/``RTAU``/``TGEAR``,
  explicit Euler at JSBSim's step; ``pow = P_c``, the steady state, while ``fcs/sl-direct`` is 0,
  i.e. during trim) and the thrust tables; the thrust acts through an external body-axis force at
  the CG, and the engine's angular momentum ``he`` adds the moments ``-he r`` (pitch) and ``he q``
  (yaw).  A zero-power electric engine with a direct thruster exists only so that JSBSim's trim has
  a throttle (``fcs/throttle-cmd-norm`` = book throttle 0-1).
* **controls:** while ``fcs/sl-direct`` = 0 the surfaces follow JSBSim's trim commands
  (``el = 25 (elevator-cmd + pitch-trim-cmd)``, ``ail = 21.5 aileron-cmd``, ``rdr = 30
  rudder-cmd``); once it is 1 they are ``fcs/sl-{elevator,aileron,rudder}-cmd-deg``, written by the
  plant, in the book's degrees and signs.

``python -m ppc_flight.aircraft.f16sl`` rewrites the files; a test checks the committed ones.
"""

from __future__ import annotations

import sys
from importlib.resources import files
from pathlib import Path

import numpy as np

from ppc_flight.aircraft import tables as tb
from ppc_flight.aircraft.stevens_lewis import BOOK_INERTIA_SLUGFT2, F16Params

SLUG_LB = 32.174049   # JSBSim's weight-to-mass factor
#: JSBSim aircraft path holding ``f16sl/``: the package data ``ppc_flight.jsbsim_aircraft`` (the
#: repository's top-level ``aircraft/``, installed with the package).
AIRCRAFT_DIR = Path(str(files("ppc_flight.jsbsim_aircraft")))
_I = "   "


def _extend(grid: np.ndarray, table: np.ndarray, axis: int, step: float):
    """Add one breakpoint ``step`` beyond each end of ``grid`` along ``axis`` of ``table``, with
    values on the straight line through the two edge breakpoints (the book's extrapolation)."""
    t = np.moveaxis(np.asarray(table, float), axis, 0)
    lo = t[0] + (t[0] - t[1]) * step / (grid[1] - grid[0])
    hi = t[-1] + (t[-1] - t[-2]) * step / (grid[-1] - grid[-2])
    out = np.concatenate([lo[None], t, hi[None]])
    return np.concatenate([[grid[0] - step], grid, [grid[-1] + step]]), np.moveaxis(out, 0, axis)


def _odd_in_beta(table_abs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(alpha, |beta|) table -> full (alpha, beta) table ``sign(beta) T(|beta|)``."""
    if np.any(table_abs[:, 0] != 0.0):
        raise ValueError("an odd-in-beta table must vanish at beta = 0")
    beta = np.concatenate([-tb.BETA_ABS_DEG[:0:-1], tb.BETA_ABS_DEG])
    full = np.concatenate([-table_abs[:, :0:-1], table_abs], axis=1)
    return beta, full


def _num(v: float) -> str:
    return f"{v:.10g}"


def _table_xml(rows: str, row_grid, data, cols: str | None = None, col_grid=None,
               ind: str = _I * 2) -> str:
    """A JSBSim ``<table>``, 1-D (``data`` (n,)) or 2-D (rows x cols)."""
    lines = [f"{ind}<table>"]
    if cols is None:
        lines.append(f"{ind} <independentVar>{rows}</independentVar>")
        lines.append(f"{ind} <tableData>")
        lines += [f"{ind}  {_num(r)} {_num(v)}" for r, v in zip(row_grid, data)]
    else:
        lines.append(f'{ind} <independentVar lookup="row">{rows}</independentVar>')
        lines.append(f'{ind} <independentVar lookup="column">{cols}</independentVar>')
        lines.append(f"{ind} <tableData>")
        lines.append(f"{ind}  {'':>8} " + " ".join(f"{_num(c):>10}" for c in col_grid))
        for r, row in zip(row_grid, data):
            lines.append(f"{ind}  {_num(r):>8} " + " ".join(f"{_num(v):>10}" for v in row))
    lines += [f"{ind} </tableData>", f"{ind}</table>"]
    return "\n".join(lines)


def _table(name: str, *args, **kwargs) -> str:
    """A named JSBSim function holding one table (see :func:`_table_xml`)."""
    return f'{_I * 2}<function name="{name}">\n{_table_xml(*args, **kwargs)}\n{_I * 2}</function>'


def _aero_tables() -> list[str]:
    """All coefficient tables as named functions ``aero/sl/<name>`` (extended for extrapolation)."""
    a_deg, el_deg, beta_deg = "aero/alpha-deg", "fcs/sl-elevator-deg", "aero/beta-deg"
    out = []
    for name, table in (("cx", tb.CX), ("cm", tb.CM)):
        ag, t = _extend(tb.ALPHA_DEG, table, 0, 10.0)
        eg, t = _extend(tb.ELEVATOR_DEG, t, 1, 12.0)
        out.append(_table(f"aero/sl/{name}", a_deg, ag, t, el_deg, eg))
    ag, t = _extend(tb.ALPHA_DEG, tb.CZ, 0, 10.0)
    out.append(_table("aero/sl/cz0", a_deg, ag, t))
    for name, table in (("cl-beta", tb.CL), ("cn-beta", tb.CN)):
        bg, full = _odd_in_beta(np.asarray(table, float))
        ag, t = _extend(tb.ALPHA_DEG, full, 0, 10.0)
        bg, t = _extend(bg, t, 1, 10.0)
        out.append(_table(f"aero/sl/{name}", a_deg, ag, t, beta_deg, bg))
    for name, table in (("dlda", tb.DLDA), ("dldr", tb.DLDR), ("dnda", tb.DNDA),
                        ("dndr", tb.DNDR)):
        ag, t = _extend(tb.ALPHA_DEG, table, 0, 10.0)
        bg, t = _extend(tb.BETA_DEG, t, 1, 10.0)
        out.append(_table(f"aero/sl/{name}", a_deg, ag, t, beta_deg, bg))
    for k, name in enumerate(tb.DAMP_NAMES):
        ag, t = _extend(tb.ALPHA_DEG, tb.DAMP[:, k], 0, 10.0)
        out.append(_table(f"aero/sl/{name.lower()}", a_deg, ag, t))
    return out


def _p(name: str) -> str:
    return f"<property>{name}</property>"


def _v(x: float) -> str:
    return f"<value>{_num(x)}</value>"


def _fn(name: str, body: str, ind: str = _I * 2) -> str:
    return f'{ind}<function name="{name}">\n{ind} {body}\n{ind}</function>'


def _aerodynamics(params: F16Params) -> str:
    s, b, c, he = params.wing_area_ft2, params.span_ft, params.chord_ft, \
        params.engine_momentum_slugft2ps
    dxcg = params.xcg_ref - params.xcg
    vt = "velocities/vt-fps"
    p, q, r = "velocities/p-aero-rad_sec", "velocities/q-aero-rad_sec", "velocities/r-aero-rad_sec"
    el, dail, drdr = "fcs/sl-elevator-deg", "aero/sl/dail", "aero/sl/drdr"
    beta = "aero/beta-deg"
    parts = [
        _fn("aero/sl/tfac", f"<difference>{_v(1.0)}<product>{_v(0.703e-5)}{_p('position/h-sl-ft')}"
                            f"</product></difference>"),
        _fn("aero/sl/qbar-psf", f"<product>{_v(0.5 * 2.377e-3)}<pow>{_p('aero/sl/tfac')}{_v(4.14)}"
                                f"</pow>{_p(vt)}{_p(vt)}</product>"),
        _fn("aero/sl/temperature-R",
            f"<ifthen><ge>{_p('position/h-sl-ft')}{_v(35000.0)}</ge>{_v(390.0)}"
            f"<product>{_v(519.0)}{_p('aero/sl/tfac')}</product></ifthen>"),
        _fn("aero/sl/mach", f"<quotient>{_p(vt)}<sqrt><product>{_v(1.4 * 1716.3)}"
                            f"{_p('aero/sl/temperature-R')}</product></sqrt></quotient>"),
        _fn("aero/sl/dail", f"<quotient>{_p('fcs/sl-aileron-deg')}{_v(20.0)}</quotient>"),
        _fn("aero/sl/drdr", f"<quotient>{_p('fcs/sl-rudder-deg')}{_v(30.0)}</quotient>"),
        _fn("aero/sl/b2v", f"<quotient>{_v(b / 2.0)}{_p(vt)}</quotient>"),
        _fn("aero/sl/c2v", f"<quotient>{_v(c / 2.0)}{_p(vt)}</quotient>"),
    ] + _aero_tables() + [
        _fn("aero/sl/cx-total", f"<sum>{_p('aero/sl/cx')}<product>{_p('aero/sl/c2v')}{_p(q)}"
                                f"{_p('aero/sl/cxq')}</product></sum>"),
        _fn("aero/sl/cy-total",
            f"<sum><product>{_v(-0.02)}{_p(beta)}</product><product>{_v(0.021)}{_p(dail)}</product>"
            f"<product>{_v(0.086)}{_p(drdr)}</product><product>{_p('aero/sl/b2v')}<sum>"
            f"<product>{_p('aero/sl/cyr')}{_p(r)}</product><product>{_p('aero/sl/cyp')}{_p(p)}"
            f"</product></sum></product></sum>"),
        _fn("aero/sl/cz-total",
            f"<sum><product>{_p('aero/sl/cz0')}<difference>{_v(1.0)}<pow><quotient>{_p(beta)}"
            f"{_v(57.3)}</quotient>{_v(2.0)}</pow></difference></product>"
            f"<product>{_v(-0.19 / 25.0)}{_p(el)}</product>"
            f"<product>{_p('aero/sl/c2v')}{_p(q)}{_p('aero/sl/czq')}</product></sum>"),
        _fn("aero/sl/cl-total",
            f"<sum>{_p('aero/sl/cl-beta')}<product>{_p('aero/sl/dlda')}{_p(dail)}</product>"
            f"<product>{_p('aero/sl/dldr')}{_p(drdr)}</product><product>{_p('aero/sl/b2v')}<sum>"
            f"<product>{_p('aero/sl/clr')}{_p(r)}</product><product>{_p('aero/sl/clp')}{_p(p)}"
            f"</product></sum></product></sum>"),
        _fn("aero/sl/cm-total",
            f"<sum>{_p('aero/sl/cm')}<product>{_p('aero/sl/c2v')}{_p(q)}{_p('aero/sl/cmq')}"
            f"</product><product>{_v(dxcg)}{_p('aero/sl/cz-total')}</product></sum>"),
        _fn("aero/sl/cn-total",
            f"<sum>{_p('aero/sl/cn-beta')}<product>{_p('aero/sl/dnda')}{_p(dail)}</product>"
            f"<product>{_p('aero/sl/dndr')}{_p(drdr)}</product><product>{_p('aero/sl/b2v')}<sum>"
            f"<product>{_p('aero/sl/cnr')}{_p(r)}</product><product>{_p('aero/sl/cnp')}{_p(p)}"
            f"</product></sum></product><product>{_v(-dxcg * c / b)}{_p('aero/sl/cy-total')}"
            f"</product></sum>"),
    ]
    qs = f"{_p('aero/sl/qbar-psf')}{_v(s)}"
    axes = [
        ("X", f"<product>{qs}{_p('aero/sl/cx-total')}</product>"),
        ("Y", f"<product>{qs}{_p('aero/sl/cy-total')}</product>"),
        ("Z", f"<product>{qs}{_p('aero/sl/cz-total')}</product>"),
        ("ROLL", f"<product>{qs}{_v(b)}{_p('aero/sl/cl-total')}</product>"),
        ("PITCH", f"<sum><product>{qs}{_v(c)}{_p('aero/sl/cm-total')}</product>"
                  f"<product>{_v(-he)}{_p('velocities/r-rad_sec')}</product></sum>"),
        ("YAW", f"<sum><product>{qs}{_v(b)}{_p('aero/sl/cn-total')}</product>"
                f"<product>{_v(he)}{_p('velocities/q-rad_sec')}</product></sum>"),
    ]
    unit = {"X": "LBS", "Y": "LBS", "Z": "LBS", "ROLL": "LBS*FT", "PITCH": "LBS*FT",
            "YAW": "LBS*FT"}
    body = "\n".join(parts)
    for axis, expr in axes:
        body += (f'\n  <axis name="{axis}" unit="{unit[axis]}">\n'
                 + _fn(f"aero/sl/{axis.lower()}", expr, _I) + "\n  </axis>")
    return f" <aerodynamics>\n{body}\n </aerodynamics>"


def _engine() -> str:
    pw, pc = "systems/sl-engine/power-pct", "systems/sl-engine/power-cmd-pct"
    thr = "fcs/throttle-pos-norm"
    target = (f"<ifthen><ge>{_p(pc)}{_v(50.0)}</ge><ifthen><ge>{_p(pw)}{_v(50.0)}</ge>{_p(pc)}"
              f"{_v(60.0)}</ifthen><ifthen><ge>{_p(pw)}{_v(50.0)}</ge>{_v(40.0)}{_p(pc)}</ifthen>"
              f"</ifthen>")
    rate = (f"<ifthen><ge>{_p(pw)}{_v(50.0)}</ge>{_v(5.0)}<max>{_v(0.1)}<min>{_v(1.0)}<difference>"
            f"{_v(1.9)}<product>{_v(0.036)}<difference>{_p('systems/sl-engine/power-target-pct')}"
            f"{_p(pw)}</difference></product></difference></min></max></ifthen>")
    thrust_tables = []
    for name, table in (("idle", tb.THRUST_IDLE), ("mil", tb.THRUST_MIL), ("max", tb.THRUST_MAX)):
        hg, t = _extend(tb.ALT_FT, table, 0, 10000.0)
        mg, t = _extend(tb.MACH, t, 1, 0.2)
        thrust_tables.append(
            f'  <fcs_function name="systems/sl-engine/thrust-{name}-lbf">\n   <function>\n'
            + _table_xml("position/h-sl-ft", hg, t, "aero/sl/mach", mg, ind="    ")
            + "\n   </function>\n  </fcs_function>")
    comps = [
        f'  <fcs_function name="{pc}">\n   <function><ifthen><le>{_p(thr)}{_v(0.77)}</le>'
        f"<product>{_v(64.94)}{_p(thr)}</product><difference><product>{_v(217.38)}{_p(thr)}"
        f"</product>{_v(117.38)}</difference></ifthen></function>\n  </fcs_function>",
        f'  <fcs_function name="systems/sl-engine/power-target-pct">\n   <function>{target}'
        f"</function>\n  </fcs_function>",
        f'  <fcs_function name="systems/sl-engine/power-rate">\n   <function>{rate}</function>\n'
        f"  </fcs_function>",
        f'  <fcs_function name="{pw}">\n   <function><ifthen><eq>{_p("fcs/sl-direct")}{_v(0.0)}'
        f"</eq>{_p(pc)}<sum>{_p(pw)}<product>{_p('simulation/dt')}"
        f"{_p('systems/sl-engine/power-rate')}<difference>"
        f"{_p('systems/sl-engine/power-target-pct')}{_p(pw)}</difference></product></sum>"
        f"</ifthen></function>\n  </fcs_function>",
    ]
    tid, tmil, tmax = (_p(f"systems/sl-engine/thrust-{n}-lbf") for n in ("idle", "mil", "max"))
    thrust = (f"<ifthen><lt>{_p(pw)}{_v(50.0)}</lt><sum>{tid}<product><difference>{tmil}{tid}"
              f"</difference>{_p(pw)}{_v(0.02)}</product></sum><sum>{tmil}<product><difference>"
              f"{tmax}{tmil}</difference><difference>{_p(pw)}{_v(50.0)}</difference>{_v(0.02)}"
              f"</product></sum></ifthen>")
    comps.append(f'  <fcs_function name="systems/sl-engine/thrust-lbf">\n   <function>{thrust}'
                 f"</function>\n   <output>external_reactions/sl-thrust/magnitude</output>\n"
                 f"  </fcs_function>")
    return (' <system name="sl-engine">\n <channel name="engine">\n'
            + "\n".join(thrust_tables + comps) + "\n </channel>\n </system>")


def _controls() -> str:
    chans = []
    for surf, gain, cmd in (("elevator", 25.0, "<sum><property>fcs/elevator-cmd-norm</property>"
                                              "<property>fcs/pitch-trim-cmd-norm</property></sum>"),
                            ("aileron", 21.5, "<property>fcs/aileron-cmd-norm</property>"),
                            ("rudder", 30.0, "<property>fcs/rudder-cmd-norm</property>")):
        chans.append(
            f'  <fcs_function name="fcs/sl-{surf}-deg">\n   <function><ifthen><eq>'
            f"{_p('fcs/sl-direct')}{_v(0.0)}</eq><product>{_v(gain)}{cmd}</product>"
            f"{_p(f'fcs/sl-{surf}-cmd-deg')}</ifthen></function>\n  </fcs_function>")
    return (' <flight_control name="f16sl">\n  <property value="0">fcs/sl-direct</property>\n'
            + "".join(f'  <property value="0">fcs/sl-{s}-cmd-deg</property>\n'
                      for s in ("elevator", "aileron", "rudder"))
            + ' <channel name="surfaces">\n' + "\n".join(chans) + "\n </channel>\n"
            " </flight_control>")


def generate(params: F16Params | None = None) -> dict[str, str]:
    """The files of ``aircraft/f16sl/`` as ``{relative path: text}``."""
    params = F16Params() if params is None else params
    mass = 1.0 / (params.g_fps2 / params.weight_lb)
    jx, jy, jz, jxz = BOOK_INERTIA_SLUGFT2
    origin = "<x> 0 </x> <y> 0 </y> <z> 0 </z>"
    fdm = f"""<?xml version="1.0"?>
<!-- GENERATED by ppc_flight/aircraft/f16sl.py from ppc_flight/aircraft/tables.py; do not edit. -->
<fdm_config name="f16sl" version="2.0" release="BETA">
 <fileheader>
  <author> ppc-flight </author>
  <description> Stevens and Lewis F-16 (Aircraft Control and Simulation, 2nd ed., App. A;
   NASA TP-1538 data): the planner's model as a JSBSim aircraft.
   xcg = {_num(params.xcg)} </description>
 </fileheader>
 <metrics>
  <wingarea unit="FT2"> {_num(params.wing_area_ft2)} </wingarea>
  <wingspan unit="FT"> {_num(params.span_ft)} </wingspan>
  <chord unit="FT"> {_num(params.chord_ft)} </chord>
  <htailarea unit="FT2"> 0 </htailarea> <htailarm unit="FT"> 0 </htailarm>
  <vtailarea unit="FT2"> 0 </vtailarea> <vtailarm unit="FT"> 0 </vtailarm>
  <location name="AERORP" unit="IN"> {origin} </location>
  <location name="EYEPOINT" unit="IN"> {origin} </location>
  <location name="VRP" unit="IN"> {origin} </location>
 </metrics>
 <mass_balance negated_crossproduct_inertia="true">
  <ixx unit="SLUG*FT2"> {_num(jx)} </ixx>
  <iyy unit="SLUG*FT2"> {_num(jy)} </iyy>
  <izz unit="SLUG*FT2"> {_num(jz)} </izz>
  <ixy unit="SLUG*FT2"> 0 </ixy>
  <ixz unit="SLUG*FT2"> {_num(-jxz)} </ixz>
  <iyz unit="SLUG*FT2"> 0 </iyz>
  <emptywt unit="LBS"> {_num(mass * SLUG_LB)} </emptywt>
  <location name="CG" unit="IN"> {origin} </location>
 </mass_balance>
 <ground_reactions/>
 <external_reactions>
  <force name="sl-thrust" frame="BODY" unit="LBS">
   <location unit="IN"> {origin} </location>
   <direction> <x> 1 </x> <y> 0 </y> <z> 0 </z> </direction>
  </force>
 </external_reactions>
 <propulsion>
  <engine file="f16sl_throttle">
   <thruster file="f16sl_direct">
    <location unit="IN"> {origin} </location>
    <orient unit="DEG"> <roll> 0 </roll> <pitch> 0 </pitch> <yaw> 0 </yaw> </orient>
   </thruster>
  </engine>
 </propulsion>
{_controls()}
{_engine()}
{_aerodynamics(params)}
</fdm_config>
"""
    engine = ('<?xml version="1.0"?>\n<!-- GENERATED by ppc_flight/aircraft/f16sl.py: a '
              "zero-power engine that gives JSBSim's trim a throttle. -->\n"
              '<electric_engine name="f16sl_throttle">\n <power unit="WATTS"> 0 </power>\n'
              "</electric_engine>\n")
    thruster = ('<?xml version="1.0"?>\n<!-- GENERATED by ppc_flight/aircraft/f16sl.py -->\n'
                '<direct name="f16sl_direct">\n</direct>\n')
    return {"f16sl.xml": fdm, "Engines/f16sl_throttle.xml": engine,
            "Engines/f16sl_direct.xml": thruster}


def write(directory: Path = AIRCRAFT_DIR / "f16sl") -> list[Path]:
    """Write :func:`generate`'s files under ``directory``; returns their paths."""
    paths = []
    for rel, text in generate().items():
        path = Path(directory) / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        paths.append(path)
    return paths


if __name__ == "__main__":  # pragma: no cover - a maintenance command
    for path in write(Path(sys.argv[1]) if len(sys.argv) > 1 else AIRCRAFT_DIR / "f16sl"):
        print(path)
