"""A straightforward vectorised-numpy Stevens-Lewis F-16 derivative (test and benchmark helper).

Written independently of the numba kernel in :mod:`ppc_flight.aircraft.stevens_lewis`: the tables
are read from :mod:`ppc_flight.aircraft.tables` through their breakpoint grids (``np.searchsorted``
cells, linear extrapolation at the edges) and every operation is a whole-batch numpy
expression.  Used by ``tests/test_f16_model_consistency.py`` as a second implementation and by
``experiments/bench_f16_model.py`` as the speed baseline.  Not part of the package.
"""

import numpy as np

from ppc_flight.aircraft import tables as tb


def _cell(grid, v):
    i = np.clip(np.searchsorted(grid, v, side="right") - 1, 0, len(grid) - 2)
    return i, (v - grid[i]) / (grid[i + 1] - grid[i])


def _lin(table, grid, v):
    i, f = _cell(grid, v)
    f = f.reshape(f.shape + (1,) * (table.ndim - 1))
    return table[i] + f * (table[i + 1] - table[i])


def _bilin(table, g1, v1, g2, v2):
    i, f = _cell(g1, v1)
    j, e = _cell(g2, v2)
    a = table[i, j] + f * (table[i + 1, j] - table[i, j])
    b = table[i, j + 1] + f * (table[i + 1, j + 1] - table[i, j + 1])
    return a + e * (b - a)


def xdot_numpy(x, u, xcg=0.35, weight_lb=32.17 / 1.57e-3, c=(-0.770, 0.02755, 1.055e-4, 1.642e-6,
               0.9604, 1.759e-2, 1.792e-5, -0.7336, 1.587e-5), he=160.0):
    """State derivative of a batch: ``x`` (B, 13), ``u`` (B, 4) -> (B, 13)."""
    g, s, b, cbar, xcgr = 32.17, 300.0, 30.0, 11.32, 0.35
    rm = g / weight_lb
    vt, al, be, phi, th, psi, p, q, r, _, _, h, pw = x.T
    thr, el, ail, rdr = u.T
    a_deg, b_deg = np.degrees(al), np.degrees(be)

    tfac = 1.0 - 0.703e-5 * h
    temp = np.where(h >= 35000.0, 390.0, 519.0 * tfac)
    mach = vt / np.sqrt(1.4 * 1716.3 * temp)
    qbar = 0.5 * 2.377e-3 * tfac ** 4.14 * vt ** 2

    cpow = np.where(thr <= 0.77, 64.94 * thr, 217.38 * thr - 117.38)
    hi_cmd, hi_act = cpow >= 50.0, pw >= 50.0
    target = np.where(hi_cmd, np.where(hi_act, cpow, 60.0), np.where(hi_act, 40.0, cpow))
    dp = target - pw
    rtau = np.where(dp <= 25.0, 1.0, np.where(dp >= 50.0, 0.1, 1.9 - 0.036 * dp))
    pdot = np.where(hi_act, 5.0, rtau) * dp
    tmil = _bilin(tb.THRUST_MIL, tb.ALT_FT, h, tb.MACH, mach)
    tidl = _bilin(tb.THRUST_IDLE, tb.ALT_FT, h, tb.MACH, mach)
    tmax = _bilin(tb.THRUST_MAX, tb.ALT_FT, h, tb.MACH, mach)
    thrust = np.where(pw < 50.0, tidl + (tmil - tidl) * pw * 0.02,
                      tmil + (tmax - tmil) * (pw - 50.0) * 0.02)

    dail, drdr = ail / 20.0, rdr / 30.0
    sgn = np.sign(b_deg)
    cxt = _bilin(tb.CX, tb.ALPHA_DEG, a_deg, tb.ELEVATOR_DEG, el)
    cyt = -0.02 * b_deg + 0.021 * dail + 0.086 * drdr
    czt = _lin(tb.CZ, tb.ALPHA_DEG, a_deg) * (1.0 - (b_deg / 57.3) ** 2) - 0.19 * el / 25.0
    clt = (sgn * _bilin(tb.CL, tb.ALPHA_DEG, a_deg, tb.BETA_ABS_DEG, np.abs(b_deg))
           + _bilin(tb.DLDA, tb.ALPHA_DEG, a_deg, tb.BETA_DEG, b_deg) * dail
           + _bilin(tb.DLDR, tb.ALPHA_DEG, a_deg, tb.BETA_DEG, b_deg) * drdr)
    cmt = _bilin(tb.CM, tb.ALPHA_DEG, a_deg, tb.ELEVATOR_DEG, el)
    cnt = (sgn * _bilin(tb.CN, tb.ALPHA_DEG, a_deg, tb.BETA_ABS_DEG, np.abs(b_deg))
           + _bilin(tb.DNDA, tb.ALPHA_DEG, a_deg, tb.BETA_DEG, b_deg) * dail
           + _bilin(tb.DNDR, tb.ALPHA_DEG, a_deg, tb.BETA_DEG, b_deg) * drdr)
    d = _lin(tb.DAMP, tb.ALPHA_DEG, a_deg).T
    b2v, cq = b / (2 * vt), cbar * q / (2 * vt)
    cxt = cxt + cq * d[0]
    cyt = cyt + b2v * (d[1] * r + d[2] * p)
    czt = czt + cq * d[3]
    clt = clt + b2v * (d[4] * r + d[5] * p)
    cmt = cmt + cq * d[6] + czt * (xcgr - xcg)
    cnt = cnt + b2v * (d[7] * r + d[8] * p) - cyt * (xcgr - xcg) * cbar / b

    uu, vv, ww = vt * np.cos(al) * np.cos(be), vt * np.sin(be), vt * np.sin(al) * np.cos(be)
    qs = qbar * s
    udot = r * vv - q * ww - g * np.sin(th) + rm * (qs * cxt + thrust)
    vdot = p * ww - r * uu + g * np.cos(th) * np.sin(phi) + rm * qs * cyt
    wdot = q * uu - p * vv + g * np.cos(th) * np.cos(phi) + rm * qs * czt
    out = np.empty_like(x)
    out[:, 0] = (uu * udot + vv * vdot + ww * wdot) / vt
    out[:, 1] = (uu * wdot - ww * udot) / (uu ** 2 + ww ** 2)
    out[:, 2] = (vt * vdot - vv * out[:, 0]) * np.cos(be) / (uu ** 2 + ww ** 2)
    psidot = (q * np.sin(phi) + r * np.cos(phi)) / np.cos(th)
    out[:, 3] = p + np.sin(th) * psidot
    out[:, 4] = q * np.cos(phi) - r * np.sin(phi)
    out[:, 5] = psidot
    c1, c2, c3, c4, c5, c6, c7, c8, c9 = c
    out[:, 6] = (c2 * p + c1 * r + c4 * he) * q + qs * b * (c3 * clt + c4 * cnt)
    out[:, 7] = (c5 * p - c7 * he) * r + c6 * (r * r - p * p) + qs * cbar * c7 * cmt
    out[:, 8] = (c8 * p - c2 * r + c9 * he) * q + qs * b * (c4 * clt + c9 * cnt)
    # body -> north/east/up with the 3-2-1 Euler angles
    cph, sph, cth, sth = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th)
    cps, sps = np.cos(psi), np.sin(psi)
    out[:, 9] = (uu * cth * cps + vv * (sph * sth * cps - cph * sps)
                 + ww * (cph * sth * cps + sph * sps))
    out[:, 10] = (uu * cth * sps + vv * (sph * sth * sps + cph * cps)
                  + ww * (cph * sth * sps - sph * cps))
    out[:, 11] = uu * sth - vv * sph * cth - ww * cph * cth
    out[:, 12] = pdot
    return out
