"""Figures 5 and 6 of the paper for a flown terrain-following run (:class:`~ppc_flight.terrain_following.flight.Flight`).

* ``figure5(path, flight, reference, terrain)``: top, the terrain elevation under the reference
  (grey), the reference altitude and the aircraft's altitude (black x at the control instants)
  against the distance along the reference; bottom, reference height minus aircraft height.
* ``figure6(path, flight, reference, terrain, corridor_m)``: top, a contour map with the corridor
  (dashed: the straight line A-B +- ``corridor_m``), the reference and the actual ground track;
  bottom, the horizontal distance to the reference against time.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ppc_flight.terrain_following.problem import M_PER_FT  # noqa: E402
from ppc_flight.util.io import write_figure_atomic  # noqa: E402


def _flown(flight):
    t = flight.column("t_s")
    e = flight.column("pe_ft") * M_PER_FT + flight.origin_east_m
    n = flight.column("pn_ft") * M_PER_FT + flight.origin_north_m
    return t, e, n, flight.column("h_ft") * M_PER_FT


def figure5(path, flight, reference, terrain) -> None:
    t, _, _, alt = _flown(flight)
    t_end = min(float(t[-1]), reference.duration_s)
    keep = reference.t_s <= t_end + 5.0
    s_ref = reference.s_m[keep] / 1000.0
    s_log = np.interp(np.clip(t, 0.0, reference.duration_s), reference.t_s, reference.s_m) / 1000.0
    ground = terrain.elevation_m(reference.east_m[keep], reference.north_m[keep])
    steps = np.searchsorted(t, flight.step_column("t_s"))
    steps = steps[steps < t.size]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True,
                                 gridspec_kw={"height_ratios": [2, 1]})
    a1.fill_between(s_ref, np.nanmin(ground) - 50.0, ground, color="0.8", label="terrain under reference")
    a1.plot(s_ref, reference.alt_m[keep], color="tab:blue", lw=1.2, label="reference")
    a1.plot(s_log[steps], alt[steps], "kx", ms=3, label="aircraft")
    a1.set_ylabel("altitude (m)")
    a1.legend(loc="upper right", fontsize=8)
    a1.set_title(f"terrain following: {flight.status}, {t[-1]:.1f} s flown")
    dv = flight.column("ref_alt_m") - alt
    a2.plot(s_log, dv, color="k", lw=0.8)
    a2.axhline(0.0, color="0.6", lw=0.6)
    a2.set_xlabel("distance along the reference (km)")
    a2.set_ylabel("ref - actual height (m)")
    fig.tight_layout()
    write_figure_atomic(fig, path, dpi=120)
    plt.close(fig)


def figure6(path, flight, reference, terrain, corridor_m: float) -> None:
    t, e, n, _ = _flown(flight)
    a = np.array([reference.east_m[0], reference.north_m[0]])
    b = np.array([reference.east_m[-1], reference.north_m[-1]])
    d = (b - a) / np.linalg.norm(b - a)
    side = np.array([-d[1], d[0]]) * corridor_m
    e_ax, n_ax = terrain.east_axis_m, terrain.north_axis_m
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 10), gridspec_kw={"height_ratios": [3, 1]})
    cs = a1.contour(e_ax / 1000.0, n_ax / 1000.0, terrain.elevation, levels=15, cmap="terrain",
                    linewidths=0.6)
    a1.clabel(cs, fontsize=6, fmt="%.0f")
    for s in (-1.0, 1.0):
        p, q = (a + s * side) / 1000.0, (b + s * side) / 1000.0
        a1.plot([p[0], q[0]], [p[1], q[1]], "k--", lw=0.8)
    a1.plot(reference.east_m / 1000.0, reference.north_m / 1000.0, color="tab:blue", lw=1.0,
            label="reference")
    a1.plot(e / 1000.0, n / 1000.0, color="k", lw=1.6, label="aircraft")
    a1.set_aspect("equal")
    a1.set_xlabel("east (km)")
    a1.set_ylabel("north (km)")
    a1.legend(loc="upper right", fontsize=8)
    dh, _ = flight.deviations()
    a2.plot(t, dh, color="k", lw=0.8)
    a2.set_xlabel("time (s)")
    a2.set_ylabel("horizontal distance to reference (m)")
    fig.tight_layout()
    write_figure_atomic(fig, path, dpi=120)
    plt.close(fig)
