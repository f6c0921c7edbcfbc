"""Open-loop model mismatch: Stevens-Lewis model vs JSBSim ``f16sl`` vs JSBSim stock ``f16``.

Each model is trimmed level at 600 km/h, ``--agl-m`` (default 150 m) above flat terrain at sea
level, then flown 10 s with the same command *increments* on top of its own trim: an elevator,
aileron or rudder doublet (+a for 1 s from t = 1 s, then -a for 1 s) or a throttle step at 1 s.
The commands go through the shared actuator model (:mod:`ppc_flight.aircraft.actuators`); the S-L model
is integrated with RK4 at the plant's step on the actuator positions.

``python experiments/model_mismatch.py --out DIR`` writes ``DIR/mismatch.png`` and
``DIR/mismatch.json``: the trims (alpha, elevator, throttle, thrust) of the three models and, for
each manoeuvre and pair (``sl_vs_f16sl``, ``sl_vs_f16``), the maximum absolute differences over
the 10 s of ``vt_fps``, ``alpha_deg``, ``beta_deg``, ``theta_deg``, ``phi_deg``, ``psi_deg``,
``p_dps``, ``q_dps``, ``r_dps``, ``h_ft`` ("abs": of the states; "response": of the changes from
each model's own trim, which removes the trim offsets).

``--calibrate`` also fits the S-L model's aileron and rudder control power (factors on the
deflections, exact for the book's model, which is linear in both) to the stock f16's aileron and
rudder doublets, adds the column ``sl_cal_vs_f16`` for every manoeuvre, a ``calibration`` section
and ``DIR/calibration.toml``.  Thrust is not calibrated: the F100-PW-229 against the book's engine
is not a scale factor of anything the book model exposes.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import jsbsim
import numpy as np

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.trim import trim_level
from ppc_flight.aircraft.actuators import ActuatorConfig, actuator_step
from ppc_flight.aircraft.jsbsim_plant import F16Plant, InitialCondition, PlantConfig
from ppc_flight.terrain.dem import Terrain

VT_FPS = 600.0 / 1.09728
DT_S = 1.0 / 120.0
DURATION_S = 10.0
#: manoeuvre -> (control index, amplitude, kind)
MANOEUVRES = {"elevator_doublet": (1, 0.5, "doublet"), "aileron_doublet": (2, 2.0, "doublet"),
              "rudder_doublet": (3, 2.0, "doublet"), "throttle_step": (0, 0.3, "step")}
#: reported quantities: (name, state index, scale)
QUANTITIES = (("vt_fps", sl.VT, 1.0), ("alpha_deg", sl.ALPHA, 180 / math.pi),
              ("beta_deg", sl.BETA, 180 / math.pi), ("theta_deg", sl.THETA, 180 / math.pi),
              ("phi_deg", sl.PHI, 180 / math.pi), ("psi_deg", sl.PSI, 180 / math.pi),
              ("p_dps", sl.P, 180 / math.pi), ("q_dps", sl.Q, 180 / math.pi),
              ("r_dps", sl.R, 180 / math.pi), ("h_ft", sl.H, 1.0))


def increments(manoeuvre: str, n: int) -> np.ndarray:
    """(n, 4) command increments of ``manoeuvre`` over n steps of DT_S."""
    j, amp, kind = MANOEUVRES[manoeuvre]
    t = np.arange(n) * DT_S
    du = np.zeros((n, 4))
    if kind == "step":
        du[t >= 1.0, j] = amp
    else:
        du[(t >= 1.0) & (t < 2.0), j] = amp
        du[(t >= 2.0) & (t < 3.0), j] = -amp
    return du


def fly_jsbsim(aircraft: str, terrain, agl_m: float, manoeuvre: str | None):
    """Trim JSBSim ``aircraft`` and fly ``manoeuvre`` (None: only trim); (plant, (n+1, 13))."""
    ic = InitialCondition(east_m=terrain.x0_m + 20_000.0, north_m=terrain.y0_m + 20_000.0,
                          agl_m=agl_m, vt_fps=VT_FPS)
    plant = F16Plant(PlantConfig(aircraft=aircraft, position_noise_var_ft2=0.0, dt_s=DT_S),
                     terrain, ic, np.random.default_rng(0))
    if manoeuvre is None:
        return plant, None
    n = round(DURATION_S / DT_S)
    cmd = np.clip(plant.trim.u + increments(manoeuvre, n), sl.U_MIN, sl.U_MAX)
    for k in range(n):
        plant.step(cmd[k])
    return plant, plant.log().x


def fly_sl(h_ft: float, manoeuvre: str, gains=(1.0, 1.0)):
    """Trim the S-L model and fly ``manoeuvre`` through the actuators; (trim, (n+1, 13)).

    ``gains`` = (aileron, rudder) control-power factors: the model sees ``gain x deflection``
    (the book's model is linear in both, so this scales every aileron or rudder term)."""
    trim = trim_level(VT_FPS, h_ft)
    n = round(DURATION_S / DT_S)
    cmd = np.clip(trim.u + increments(manoeuvre, n), sl.U_MIN, sl.U_MAX)
    act = ActuatorConfig()
    pos = np.empty_like(cmd)
    p = trim.u[None].copy()
    for k in range(n):
        p = actuator_step(p, cmd[k][None], DT_S, act.tau_s_array(), act.rate_array(),
                          act.lo_array(), act.hi_array())
        pos[k] = p[0]
    pos[:, sl.AILERON] *= gains[0]
    pos[:, sl.RUDDER] *= gains[1]
    return trim, sl.simulate(trim.x, pos, dt=DT_S, steps_per_control=1)


def calibrate(h_ft: float, x_f16: dict) -> dict:
    """Aileron and rudder control-power factors of the S-L model that best reproduce the stock
    f16's roll-rate response to the aileron doublet and yaw-rate and sideslip responses to the
    rudder doublet (least squares over the 10 s, responses about each model's own trim)."""
    from scipy.optimize import minimize_scalar

    def cost(gain, manoeuvre, channels, other):
        gains = (gain, other) if manoeuvre == "aileron_doublet" else (other, gain)
        x = fly_sl(h_ft, manoeuvre, gains)[1]
        ref = x_f16[manoeuvre]
        n = min(len(x), len(ref))
        return sum(float(np.sum(((x[:n, k] - x[0, k]) - (ref[:n, k] - ref[0, k])) ** 2))
                   for k in channels)

    k_ail = minimize_scalar(cost, bounds=(0.05, 2.0), method="bounded",
                            args=("aileron_doublet", (sl.P,), 1.0), options={"xatol": 1e-4}).x
    k_rdr = minimize_scalar(cost, bounds=(0.05, 2.0), method="bounded",
                            args=("rudder_doublet", (sl.R, sl.BETA), k_ail),
                            options={"xatol": 1e-4}).x
    return {"aileron_gain": float(k_ail), "rudder_gain": float(k_rdr)}


def differences(xa: np.ndarray, xb: np.ndarray) -> dict:
    n = min(len(xa), len(xb))
    out = {"abs": {}, "response": {}, "steps_compared": n}
    for name, k, scale in QUANTITIES:
        a, b = xa[:n, k], xb[:n, k]
        out["abs"][name] = float(np.max(np.abs(a - b)) * scale)
        out["response"][name] = float(np.max(np.abs((a - a[0]) - (b - b[0]))) * scale)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, type=Path, help="output directory")
    ap.add_argument("--agl-m", type=float, default=150.0, help="start height above ground, m")
    ap.add_argument("--calibrate", action="store_true",
                    help="also fit aileron/rudder control-power factors of the S-L model to the "
                         "stock f16 and report the mismatch after (sl_cal_vs_f16)")
    args = ap.parse_args(argv)
    jsbsim.FGJSBBase().debug_lvl = 0
    terrain = Terrain.from_array(np.zeros((81, 81)), dx_m=500.0)
    h_ft = args.agl_m / 0.3048
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"condition": {"vt_fps": VT_FPS, "agl_m": args.agl_m, "terrain_m": 0.0,
                            "dt_s": DT_S, "duration_s": DURATION_S,
                            "manoeuvres": {k: {"control": sl.INPUT_NAMES[v[0]], "amplitude": v[1],
                                               "kind": v[2]} for k, v in MANOEUVRES.items()}},
              "trims": {}, "mismatch": {}}
    traces = {}
    for name in MANOEUVRES:
        sl_trim, x_sl = fly_sl(h_ft, name)
        p_sl, x_f16sl = fly_jsbsim("f16sl", terrain, args.agl_m, name)
        p_f16, x_f16 = fly_jsbsim("f16", terrain, args.agl_m, name)
        traces[name] = {"S-L": x_sl, "JSBSim f16sl": x_f16sl, "JSBSim f16": x_f16}
        result["mismatch"][name] = {"sl_vs_f16sl": differences(x_sl, x_f16sl),
                                    "sl_vs_f16": differences(x_sl, x_f16),
                                    "f16_status": p_f16.status.value,
                                    "f16sl_status": p_sl.status.value}
    if args.calibrate:
        gains = calibrate(h_ft, {name: traces[name]["JSBSim f16"] for name in MANOEUVRES})
        result["calibration"] = {**gains, "fitted_on": {"aileron_gain": "aileron_doublet p",
                                                        "rudder_gain": "rudder_doublet r, beta"}}
        for name in MANOEUVRES:
            x_cal = fly_sl(h_ft, name, (gains["aileron_gain"], gains["rudder_gain"]))[1]
            traces[name]["S-L calibrated"] = x_cal
            result["mismatch"][name]["sl_cal_vs_f16"] = differences(
                x_cal, traces[name]["JSBSim f16"])
        (args.out / "calibration.toml").write_text(
            "# S-L control-power factors fitted to JSBSim's stock f16 by "
            "experiments/model_mismatch.py\n"
            + "".join(f"{k} = {v:.4f}\n" for k, v in gains.items()))
    mvec = sl.model_vector()
    mach_sl, _ = sl.air_data(VT_FPS, h_ft)
    result["trims"]["sl"] = _trim_row(sl_trim.x, sl_trim.u,
                                      sl.thrust(sl_trim.x[sl.POW], h_ft, mach_sl, mvec))
    for aircraft in ("f16sl", "f16"):
        plant, _ = fly_jsbsim(aircraft, terrain, args.agl_m, None)
        result["trims"][aircraft] = _trim_row(plant.trim.x, plant.trim.u, plant.trim.thrust_lbf)
    (args.out / "mismatch.json").write_text(json.dumps(result, indent=2))
    _plot(traces, args.out / "mismatch.png")
    print(json.dumps(result["trims"], indent=1))
    for name, m in result["mismatch"].items():
        print(name, {pair: {k: round(v, 3) for k, v in m[pair]["response"].items()}
                     for pair in ("sl_vs_f16sl", "sl_vs_f16", "sl_cal_vs_f16") if pair in m})
    if "calibration" in result:
        print("calibration", result["calibration"])
    return 0


def _trim_row(x, u, thrust_lbf) -> dict:
    return {"alpha_deg": math.degrees(x[sl.ALPHA]), "elevator_deg": float(u[sl.ELEVATOR]),
            "aileron_deg": float(u[sl.AILERON]), "rudder_deg": float(u[sl.RUDDER]),
            "throttle": float(u[sl.THROTTLE]), "thrust_lbf": float(thrust_lbf),
            "pow": float(x[sl.POW])}


def _plot(traces: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = QUANTITIES[:1] + QUANTITIES[1:2] + QUANTITIES[3:6] + QUANTITIES[-1:]
    fig, axes = plt.subplots(len(traces), len(shown), figsize=(3.0 * len(shown), 2.4 * len(traces)),
                             squeeze=False)
    for i, (man, models) in enumerate(traces.items()):
        for j, (name, k, scale) in enumerate(shown):
            ax = axes[i, j]
            for label, x in models.items():
                ax.plot(np.arange(len(x)) * DT_S, x[:, k] * scale, label=label, lw=1.2)
            ax.set_title(f"{man}: {name}", fontsize=8)
            ax.tick_params(labelsize=7)
            if i == len(traces) - 1:
                ax.set_xlabel("t, s", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
