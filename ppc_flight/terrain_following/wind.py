"""Online estimation of the steady wind from the GPS positions, as an air-data/GPS fusion does.

The aircraft's states but the positions are air-relative and observed exactly (the air data), so
the model predicts the displacement through the air mass over a control interval,
``d_k = f_pos(x_{k-1}, u_{k-1}; theta^, w = 0) - pos_{k-1}`` (ft, grid frame), and what the GPS
adds to it is the wind.  A linear Kalman filter of ``z = (pos (3) ft, w (3) ft/s)`` with
``w = (north, east, down)`` in the terrain grid's frame (h up, so the down wind lowers h)::

    pos_k = pos_{k-1} + d_k + T G w_{k-1} + v_k,     v_k ~ N(0, s_v^2 I_3)   (the plant's kick)
    w_k   = w_{k-1} + q_k,                          q_k ~ N(0, walk_sd^2 I_3)
    y_k   = pos_k + e_k,                            e_k ~ N(0, s_w^2 I_3)   (GPS)

``G = diag(1, 1, -1)``, ``T`` the control interval, ``z_0 ~ N((y_0, 0), diag(s_w^2 I_3,
prior_sd^2, prior_sd^2, prior_sd_down^2))``.  It is exact for this linear-Gaussian model given
``d_k``; what the model gets wrong in ``d_k`` (a few cm over 0.32 s from the exactly observed air
data) it reads as wind, and gusts faster than ``walk_sd`` allows it averages.  The planner's
rollouts (and the filter's particles) move with the posterior mean of ``w``
(:mod:`~ppc_flight.terrain_following.rollout`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppc_flight.terrain_following.config import TFWindEstimateConfig

#: the down component lowers the altitude h (up)
_UP = np.array([1.0, 1.0, -1.0])


@dataclass(frozen=True)
class WindKalman:
    """The filter of the module docstring for one flight: ``config`` the ``[wind_estimate]``
    section, ``interval_s`` the control interval (s), ``noise_var_ft2`` and ``gps_var_ft2`` the
    position kick and GPS variances (ft^2)."""

    config: TFWindEstimateConfig
    interval_s: float
    noise_var_ft2: float
    gps_var_ft2: float

    def initial(self, y_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``z_0`` (6,) and its covariance (6, 6) from the first GPS position ``y_pos`` (3,) ft."""
        c = self.config
        mean = np.concatenate([np.asarray(y_pos, dtype=np.float64), np.zeros(3)])
        var = [self.gps_var_ft2] * 3 + [c.prior_sd_fps ** 2] * 2 + [c.prior_sd_down_fps ** 2]
        return mean, np.diag(var)

    def update(self, mean: np.ndarray, cov: np.ndarray, displacement_ft: np.ndarray,
               y_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(z_k, P_k)`` from ``(z_{k-1}, P_{k-1})``, the model's air-relative
        ``displacement_ft`` (3,) over the interval and the GPS position ``y_pos`` (3,) ft."""
        f = np.eye(6)
        f[:3, 3:] = self.interval_s * np.diag(_UP)
        q = np.diag([self.noise_var_ft2] * 3 + [self.config.walk_sd_fps ** 2] * 3)
        z_pred = f @ mean
        z_pred[:3] += displacement_ft
        p_pred = f @ cov @ f.T + q
        s = p_pred[:3, :3] + self.gps_var_ft2 * np.eye(3)
        gain = np.linalg.solve(s, p_pred[:3, :]).T                              # (6, 3)
        a = np.eye(6)
        a[:, :3] -= gain
        new_cov = a @ p_pred @ a.T + self.gps_var_ft2 * gain @ gain.T          # Joseph form
        return z_pred + gain @ (np.asarray(y_pos) - z_pred[:3]), 0.5 * (new_cov + new_cov.T)


def wind_moments(mean: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The wind's posterior mean and standard deviation ``(3,)`` each (ft/s) of ``(z, P)``."""
    return mean[3:], np.sqrt(np.maximum(np.diag(cov)[3:], 0.0))
