"""A linear-Gaussian planning problem with a closed-form marginal MAP, for the SAME tests.

x_{t+1} = A x_t + u_t + v_t (scalar), v_t ~ N(0, SV^2), N steps;
log r(c, u) = -sum_{t=1..N} Q x_t^2 - LAM sum_t u_t^2.
The predictive (12) is N(M_PRED, S_PRED^2) and y = x_k + N(0, S_OBS^2), so the posterior of
c = (x_k, v) is Gaussian and p~(u | h) ∝ E_c[r(c, u)] is a Gaussian function of u.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ppc_flight.core.model import no_memo

A, SV, Q, LAM, M_PRED, S_PRED, S_OBS, N = 1.1, 0.5, 1.0, 0.3, 2.0, 0.6, 0.5, 3


@njit(cache=True)
def linear_kernel(x0, v, u, p, memo, out):
    """The log-reward kernel: ``p = (A, Q, LAM)`` ``(3,)``, no memo."""
    for b in range(x0.shape[0]):
        x = x0[b, 0]
        total = 0.0
        for t in range(u.shape[0]):
            x = p[0] * x + u[t, 0] + v[b, t, 0]
            total -= p[1] * x * x + p[2] * u[t, 0] * u[t, 0]
        out[b] = total


@dataclass(frozen=True)
class LinearModel:
    nx: int = 1
    nu: int = 1

    def sample_initial(self, n, rng):
        return M_PRED + S_PRED * rng.standard_normal((n, 1))

    def sample_transition(self, x, u, rng):  # not used by the planner tests
        raise NotImplementedError

    def log_likelihood(self, y, x):
        return -0.5 * ((x[:, 0] - y[0]) / S_OBS) ** 2


@dataclass(frozen=True)
class LinearHorizon:
    u_box: float = 50.0
    horizon: int = N
    nx: int = 1
    nu: int = 1
    nv: int = 1

    @property
    def u_low(self):
        return np.array([-self.u_box])

    @property
    def u_high(self):
        return np.array([self.u_box])

    @property
    def kernel(self):
        return linear_kernel

    @property
    def params(self):
        return np.array([A, Q, LAM])

    def sample_disturbances(self, n, rng):
        return SV * rng.standard_normal((n, self.horizon, 1))

    def new_memo(self):
        return no_memo()


class Gaussian1D:
    def __init__(self, mean, sd):
        self.mean, self.sd = mean, sd

    def sample(self, n, rng):
        return self.mean + self.sd * rng.standard_normal((n, 1))


def posterior_of_x(y):
    prec = 1 / S_PRED ** 2 + 1 / S_OBS ** 2
    return (M_PRED / S_PRED ** 2 + y / S_OBS ** 2) / prec, 1 / prec


def marginal_map(y, noise=True):
    """argmax_u E_c[r(c, u)] with c ~ posterior (noise=False: c at its mean, the deterministic
    plan, for contrast).  x = G u + K c, c = (x_k, v_1..v_N)."""
    G = np.array([[A ** (t - s) if s <= t else 0.0 for s in range(N)] for t in range(N)])
    K = np.zeros((N, N + 1))
    for t in range(N):
        K[t, 0] = A ** (t + 1)
        for s in range(t + 1):
            K[t, 1 + s] = A ** (t - s)
    m_x, v_x = posterior_of_x(y)
    mu = np.concatenate([[m_x], np.zeros(N)])
    sigma = np.diag(np.concatenate([[v_x], np.full(N, SV ** 2)]))
    S = K @ sigma @ K.T if noise else np.zeros((N, N))
    W = np.linalg.inv(S + np.eye(N) / (2 * Q))
    return -np.linalg.solve(G.T @ W @ G + 2 * LAM * np.eye(N), G.T @ W @ K @ mu)
