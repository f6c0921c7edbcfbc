"""A simulated problem from a batched step function and Gaussian noise sizes (paper (1)-(2)).

Most research problems are a discrete-time (or discretised) system with Gaussian disturbances and
a noisy full-state observation::

    x_k = step(x_{k-1}, u_{k-1}, v_k),   v_k ~ N(v_mean, diag(v_std^2))           (1)
    y_k = x_k + w_k,                     w_k ~ N(0, diag(obs_std^2))              (2)
    x_0 ~ N(start, diag(prior_std^2))

Given the batched ``step`` (a numba kernel ``step(x (B, nx), u (B, nu), v (B, nv), params,
out (B, nx))`` that writes each row's next state, ``v`` entering however the model says: an
additive kick, a friction coefficient ...) and the noise sizes, this module builds the three
objects a problem needs besides its reward kernel:

* :class:`SimulatedModel` -- the filter's :class:`~ppc_flight.core.model.StateSpaceModel`;
* :class:`SimulatedPlant` -- the "true" system of the closed loop
  (:class:`~ppc_flight.core.loop.Plant`), drawing its disturbances and observation noise from its
  own generator (observation, disturbance, observation, ...), so a seed gives the same plant to
  every controller; it records the states at the control instants and the applied controls;
* :class:`KernelHorizon` -- the planner's :class:`~ppc_flight.core.model.HorizonProblem` around a
  log-reward kernel, with the same disturbance distribution for every interval of the horizon.

>>> import numpy as np
>>> from ppc_flight.util.jit import kernel
>>> @kernel(cache=False)
... def drift(x, u, v, params, out):
...     for b in range(x.shape[0]):
...         out[b, 0] = x[b, 0] + params * u[b, 0] + v[b, 0]
>>> model = SimulatedModel(drift, 0.1, nu=1, start=(0.0,), prior_std=(0.01,),
...                        disturbance=GaussianNoise((0.0,), (0.001,)), obs_std=(0.1,))
>>> plant = SimulatedPlant(model, np.random.default_rng(0))
>>> plant.apply(np.array([1.0])), round(float(plant.x[0]), 2)
('running', 0.1)
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import numpy as np

from ppc_flight.core.loop import RUNNING


class GaussianNoise(NamedTuple):
    """Independent normal components: ``mean`` and ``std`` ``(n,)``."""

    mean: tuple[float, ...]
    std: tuple[float, ...]

    @property
    def size(self) -> int:
        return len(self.mean)

    def sample(self, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
        """Draws of shape ``shape + (n,)``: ``mean + std * N(0, 1)``."""
        return (np.asarray(self.mean, dtype=np.float64) + np.asarray(self.std, dtype=np.float64)
                * rng.standard_normal(tuple(shape) + (self.size,)))


class SimulatedModel:
    """The :class:`~ppc_flight.core.model.StateSpaceModel` (1)-(2) of a batched ``step`` kernel
    with parameters ``params`` (module docstring): ``nu`` controls, the prior mean ``start`` and
    std ``prior_std`` ``(nx,)``, the ``disturbance`` :class:`GaussianNoise` ``(nv,)`` and the
    observation noise std ``obs_std`` ``(nx,)``."""

    def __init__(self, step: Any, params: Any, *, nu: int, start, prior_std,
                 disturbance: GaussianNoise, obs_std):
        self.step, self.params, self.nu = step, params, int(nu)
        self.start = np.asarray(start, dtype=np.float64)
        self.prior_std = np.asarray(prior_std, dtype=np.float64)
        self.disturbance = disturbance
        self.obs_std = np.asarray(obs_std, dtype=np.float64)
        self.nx = self.start.size
        for name in ("prior_std", "obs_std"):
            if getattr(self, name).shape != (self.nx,):
                raise ValueError(f"{name} must have one entry per state ({self.nx})")

    @property
    def nv(self) -> int:
        return self.disturbance.size

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` draws of ``x_0 ~ N(start, diag(prior_std^2))``, ``(n, nx)``."""
        return self.start + self.prior_std * rng.standard_normal((n, self.nx))

    def advance(self, x: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``step`` of the rows ``x`` ``(B, nx)`` under the controls ``u`` ``(B, nu)`` and the
        disturbances ``v`` ``(B, nv)``: ``(B, nx)``."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        out = np.empty_like(x)
        self.step(x, np.ascontiguousarray(u, dtype=np.float64),
                  np.ascontiguousarray(v, dtype=np.float64), self.params, out)
        return out

    def sample_transition(self, x: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw ``x_k`` (1) for each row of ``x`` ``(B, nx)`` under the one control ``u``
        ``(nu,)``: ``(B, nx)``."""
        n = x.shape[0]
        v = self.disturbance.sample((n,), rng)
        return self.advance(x, np.broadcast_to(np.asarray(u, dtype=np.float64), (n, self.nu)), v)

    def observe(self, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``y = x + w`` (2) for one state ``x`` ``(nx,)``."""
        return x + self.obs_std * rng.standard_normal(self.nx)

    def log_likelihood(self, y: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``log N(y; x[b], diag(obs_std^2))`` for each row of ``x`` ``(B, nx)``: ``(B,)``."""
        s = self.obs_std
        e = (x - y) / s
        return -0.5 * np.sum(e * e, axis=1) - np.sum(np.log(s)) - 0.5 * self.nx * np.log(2 * np.pi)


class SimulatedPlant:
    """The true system of a :class:`SimulatedModel` (a :class:`~ppc_flight.core.loop.Plant`),
    started at the model's ``start``.  Draws from ``rng`` in the order observation, disturbance,
    observation, ...; records ``states`` (the control instants, ``(K + 1, nx)``) and ``controls``
    (``(K, nu)``).  Its status becomes ``"non_finite"`` when the state diverges."""

    def __init__(self, model: SimulatedModel, rng: np.random.Generator):
        self.model, self.rng = model, rng
        self.x = model.start.copy()
        self.states, self.controls = [self.x.copy()], []
        self.status = RUNNING

    def observe(self) -> np.ndarray:
        """``y = x + w`` of the present state, ``(nx,)``."""
        return self.model.observe(self.x, self.rng)

    def interval(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The state after one control interval under ``u`` ``(nu,)`` with the disturbance ``v``
        ``(nv,)`` (a subclass may record more of it)."""
        return self.model.advance(self.x[None], u[None], v[None])[0]

    def apply(self, u: np.ndarray) -> str:
        """One control interval under ``u`` ``(nu,)``; returns the status."""
        u = np.asarray(u, dtype=np.float64)
        self.controls.append(u.tolist())
        self.x = self.interval(u, self.model.disturbance.sample((1,), self.rng)[0])
        self.states.append(self.x.copy())
        if not np.all(np.isfinite(self.x)):
            self.status = "non_finite"
        return self.status


class KernelHorizon:
    """The :class:`~ppc_flight.core.model.HorizonProblem` of a log-reward ``kernel`` with
    ``params``: ``horizon`` N intervals, ``nx`` states, the control box ``u_low``, ``u_high``
    ``(nu,)`` and the ``disturbance`` of every interval (:class:`GaussianNoise` ``(nv,)``, so
    ``v`` is ``(B, N, nv)``).  ``memo`` makes the kernel's memo (default: none); ``kernel_each``
    is the optional kernel of the contract (:mod:`ppc_flight.core.model`); ``symbolic(params)``
    makes its optional :class:`~ppc_flight.core.model.SymbolicModel` (gradient NMPC) and
    ``stagewise(params)`` its optional :class:`~ppc_flight.core.model.StagewiseModel` (iLQR):
    given, the horizon offers ``symbolic()`` / ``stagewise()``.  Picklable when its kernels,
    functions and parameters are (module-level functions, NamedTuple params)."""

    def __init__(self, kernel: Any, params: Any, *, horizon: int, nx: int, u_low, u_high,
                 disturbance: GaussianNoise, memo=None, kernel_each: Any = None,
                 symbolic=None, stagewise=None):
        self.kernel, self.params = kernel, params
        self.horizon, self.nx = int(horizon), int(nx)
        self.u_low = np.asarray(u_low, dtype=np.float64)
        self.u_high = np.asarray(u_high, dtype=np.float64)
        self.nu = self.u_low.size
        self.disturbance = disturbance
        self.nv = disturbance.size
        self._memo = memo
        if kernel_each is not None:
            self.kernel_each = kernel_each
        if symbolic is not None:
            self.symbolic = functools.partial(symbolic, params)
        if stagewise is not None:
            self.stagewise = functools.partial(stagewise, params)

    def new_memo(self):
        """A fresh memo of the kernel (an empty array when it keeps none)."""
        return np.empty(0) if self._memo is None else self._memo()

    def sample_disturbances(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` draws of ``v`` (11), ``(n, N, nv)``."""
        return self.disturbance.sample((n, self.horizon), rng)
