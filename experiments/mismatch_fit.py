"""Batch least-squares fit of the constant model mismatch to a flown F-16 flight.

The online filter (:mod:`ppc_flight.terrain_following.filter`) estimates the nine mismatch
parameters recursively.  This script fits them once, over a whole flight: for every control
interval k it predicts the exactly observed states (VT, alpha, beta, p, q, r) at ``t_{k+1}`` from
the observed state at ``t_k`` and the applied control with the planner's model, and minimises
the sum of squared innovations (each channel in units of its ``mismatch.innovation`` scale)
over ``theta`` (scipy ``least_squares``).  It reports

* ``theta_star``: the best constant mismatch, next to the prior mean and the filter's final
  estimate (``summary.json`` ``mismatch_final``, when the flight estimated it);
* the innovation RMS per channel at the prior mean and at ``theta_star``: what nine constant
  parameters cannot explain is what the innovation scales must cover (the shipped scales are
  these residuals rounded up), and ``theta_star``'s spool rate is the stock f16's calibration
  ``model.f16_spool_rate_factor``.

``python experiments/mismatch_fit.py --flight OUT/fly [--out DIR]`` (a folder written by
``ppc-flight fly``; its plant and configuration are read from ``summary.json``) writes
``DIR/mismatch_fit.json`` (default: the flight's folder).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.actuators import ActuatorConfig
from ppc_flight.aircraft.jsbsim_plant import LOG_COLUMNS
from ppc_flight.terrain.dem import Terrain
from ppc_flight.terrain_following.config import TFConfig
from ppc_flight.terrain_following.filter import INNOVATION_STATES, MismatchPrior
from ppc_flight.terrain_following.params import pack_params
from ppc_flight.terrain_following.problem import TerrainFollowingProblem
from ppc_flight.terrain_following.state import MISMATCH_NAMES, mismatch_prior_mean, planner_state
from ppc_flight.util.io import read_json, write_json_atomic
from ppc_flight.util.validation import from_mapping

CHANNELS = ("vt_fps", "alpha_deg", "beta_deg", "p_dps", "q_dps", "r_dps")
#: state units -> the channels' display units
TO_DISPLAY = np.array([1.0] + [180.0 / math.pi] * 5)


def prediction_problem(config: TFConfig, aircraft: str) -> TerrainFollowingProblem:
    """A problem whose ``predict`` is the planner's model (terrain and reference are unused by
    the prediction: a flat dummy)."""
    flat = Terrain.from_array(np.zeros((4, 4)), dx_m=1000.0)
    ref = np.zeros(2)
    params = pack_params(config, flat, ref, ref, ref, config.model.control_interval_s, 0.0, 0.0,
                         ActuatorConfig(), aircraft)
    return TerrainFollowingProblem(config, params)


def innovations(problem, theta, y, surfaces, t, u) -> np.ndarray:
    """``(K-1, 6)``: observed minus predicted ``INNOVATION_STATES`` over each interval."""
    rows = np.array([planner_state(y[k], surfaces[k], t[k], theta, np.zeros(3)) for k in range(len(t) - 1)])
    pred = np.array([problem.predict(rows[k:k + 1], u[k], per_row=True)[0]
                     for k in range(len(rows))])
    return y[1:, INNOVATION_STATES] - pred[:, INNOVATION_STATES]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flight", required=True, help="a folder written by ppc-flight fly")
    ap.add_argument("--out", default=None, help="output folder (default: the flight's)")
    args = ap.parse_args()
    folder = Path(args.flight)
    summary = read_json(folder / "summary.json")
    config = from_mapping(TFConfig, summary["config"])
    aircraft = summary["plant"]
    log = np.load(folder / "flight_log.npz")
    columns = [str(c) for c in log["step_columns"]]
    steps, plant = log["steps"], log["plant_log"]
    y = steps[:, [columns.index("y_" + n) for n in sl.STATE_NAMES]]
    u = steps[:, [columns.index("u_" + n) for n in sl.INPUT_NAMES]]
    t = steps[:, columns.index("t_s")]
    at = np.searchsorted(plant[:, LOG_COLUMNS.index("t_s")], t - 1e-9)
    surfaces = plant[at][:, [LOG_COLUMNS.index(c) for c in
                             ("pos_elevator_deg", "pos_aileron_deg", "pos_rudder_deg")]]

    problem = prediction_problem(config, aircraft)
    prior = MismatchPrior.from_config(config.mismatch, mismatch_prior_mean(config, aircraft))
    scale = prior.innovation_sd

    def rms(theta):
        e = innovations(problem, theta, y, surfaces, t, u)
        return np.sqrt(np.mean(e * e, axis=0)) * TO_DISPLAY

    fit = least_squares(lambda th: (innovations(problem, th, y, surfaces, t, u) / scale).ravel(),
                        prior.mean, x_scale=prior.prior_sd)
    result = {
        "flight": str(folder), "plant": aircraft, "intervals": int(len(t) - 1),
        "parameters": list(MISMATCH_NAMES),
        "prior_mean": prior.mean.tolist(), "theta_star": fit.x.tolist(),
        "spool_rate_factor_star": float(math.exp(fit.x[MISMATCH_NAMES.index("log_spool_rate")])),
        "online_final": summary.get("mismatch_final"),
        "innovation_rms_prior": dict(zip(CHANNELS, rms(prior.mean).tolist())),
        "innovation_rms_theta_star": dict(zip(CHANNELS, rms(fit.x).tolist())),
        "innovation_scales": dict(zip(CHANNELS, (scale * TO_DISPLAY).tolist())),
    }
    out = Path(args.out) if args.out else folder
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "mismatch_fit.json", result)
    print(json.dumps({k: result[k] for k in ("theta_star", "spool_rate_factor_star",
                                             "innovation_rms_prior", "innovation_rms_theta_star")},
                     indent=1))


if __name__ == "__main__":
    main()
