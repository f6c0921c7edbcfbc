"""Iterative LQR (Gauss-Newton DDP) baseline on a problem's stages with residuals.

Any horizon problem that offers ``problem.stagewise()`` (a
:class:`~ppc_flight.core.model.StagewiseModel`; the F-16's in
:mod:`ppc_flight.terrain_following.stages`) gets it.  It minimises the kernel's cost of the
posterior mean ``x`` with no disturbance (certainty equivalence, as NMPC with one scenario)::

    min_u  J(u) = sum_i |r_i(z_i, u_i)|^2,   z_{i+1} = f_i(z_i, u_i),   u_low <= u_i <= u_high

(``r_i`` the residuals of the instant that interval ``i`` ends at; ``J = -log r(x, u)`` with
``v = 0``).  One iteration (Li & Todorov 2004; Tassa, Erez & Todorov 2012):

1. **Jacobians by finite differences of the model itself**: for every interval, one batched
   ``step`` of ``1 + nz + nu`` rows (the nominal and each stage-state and control component
   moved by ``fd_step * (1 + |value|)``) gives ``A_i = df/dz``, ``B_i = df/du`` and the
   residual Jacobians ``Rz_i``, ``Ru_i`` (forward differences; interval 0 needs no ``A``).
2. **Backward pass, Gauss-Newton**: the stage cost's gradient ``2 R' r`` and Hessian ``2 R' R``
   (no second derivatives of the residuals), ``Q_uu + mu D`` with ``D = diag(range(u)^-2)`` (a
   Levenberg-Marquardt step measured in units of the control box).  Controls at a bound whose
   gradient pushes outwards are held (their rows of the gains are zero: the active set of a
   box-constrained Newton step); the others get ``k = -Q_uu^-1 Q_u``, ``K = -Q_uu^-1 Q_uz``.
3. **Forward pass, Levenberg-Marquardt**: ``u_i <- clip(u_i + k_i + K_i (z~_i - z_i))`` rolled
   out through the model; if it lowers ``J`` the step is taken and ``mu`` shrinks by
   ``mu_factor`` (down to ``mu_min``); if not, ``mu`` grows by it and the backward pass is
   solved again on the same Jacobians (``tries`` times at most; a forward pass costs
   ``1 / (1 + nz + nu)`` of the Jacobians).  The Gauss-Newton model of a long horizon of an
   unstable aircraft is good only close to the trajectory (the F-16's control Jacobian has
   singular values from 50 down to 1e-19), so ``mu`` acts as a trust region.

A start (a control sequence iterated on) ends once an accepted step lowers ``J`` by less than
``tolerance`` relative, when no try of an iteration lowers it, when its Jacobians are not finite,
or at its iteration cap (at once, counted as one iteration, where its rollout's cost is not
finite).  The knob of the registry is the number of iterations per plan over all its starts (the
first horizon ``FIRST_FACTOR`` times as many), and a plan never takes more: the first start is the
warm start ``u_init`` (shifting is the controller's) and may take all of them; another start
begins while the iterations left are at least the mean a start has taken so far
(:func:`~ppc_flight.baselines.planner.another_start`), capped at what is left, from
``u_init`` plus independent normal perturbations of sd ``restart_spread`` times each control's
range (clipped to the box; drawn from the plan's ``rng``), at most ``restarts`` of them.  So a
converged plan spends the rest of its budget looking for a better local optimum nearby; the plan
is the start of least ``J``.  ``evaluations`` counts the one-interval model steps divided by the
horizon (whole rollouts of one replicate).

**Against a deadline** (:class:`~ppc_flight.core.planner.Budget`) the starts and their iterations
go on while another fits (:func:`~ppc_flight.core.planner.time_for_more`; for a start, the mean
time the starts took to the end of their first iteration is left), the clock read after every
iteration, each start capped at ``DEADLINE_HEADROOM`` times ``iterations``; the first start
always runs (at least one iteration).  The work is the iterations
of each start: ``Budget(work=...)`` runs each start with its logged count as its cap, the same
iterations on the same draws.  A plan whose starts ran out and whose last start converged is
``converged``.

>>> ILQRConfig(tries=0)
Traceback (most recent call last):
...
ppc_flight.errors.ConfigError: tries = 0 is out of range: allowed [1, 30] (steps tried per iteration, mu growing by mu_factor after each that does not lower J)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from ppc_flight.baselines.planner import PlanOnce, another_start, control_box, optional_model
from ppc_flight.core.model import StagewiseModel
from ppc_flight.core.planner import (DEADLINE_HEADROOM, Budget, Plan, Replicates, fits,
                                     time_for_more)
from ppc_flight.harness.controllers import FIRST_FACTOR, ControllerSpec, baseline
from ppc_flight.util.validation import param, validate


@dataclass(frozen=True)
class ILQRConfig:
    """iLQR's settings (module docstring)."""

    iterations: int = param(8, lo=1, hi=10_000,
                            doc="iterations per plan over its starts, never exceeded (the knob)")
    restarts: int = param(1000, lo=0, hi=100_000,
                          doc="the most starts after the warm start, begun while the iterations "
                              "last (module docstring)")
    restart_spread: float = param(0.05, lo=0.0, hi=1.0,
                                  doc="sd of a further start's perturbation of the warm start, as "
                                      "a fraction of each control's range")
    tries: int = param(8, lo=1, hi=30,
                       doc="steps tried per iteration, mu growing by mu_factor after each that "
                           "does not lower J")
    mu_initial: float = param(1e3, lo=0.0, lo_open=True,
                              doc="initial Levenberg-Marquardt weight on the control step (in "
                                  "units of the control box) at every plan")
    mu_min: float = param(1e-3, lo=0.0, lo_open=True, doc="the smallest mu")
    mu_factor: float = param(3.0, lo=1.0, lo_open=True,
                             doc="mu shrinks by this after an accepted step and grows after a "
                                 "failed one")
    fd_step: float = param(1e-6, lo=1e-12, hi=1e-1,
                           doc="finite-difference step, relative to 1 + |value|")
    tolerance: float = param(1e-6, lo=0.0, doc="stop once an accepted step lowers J by less "
                                              "than this, relative")

    def __post_init__(self):
        validate(self)


class CountedSteps:
    """A :class:`StagewiseModel` that counts its one-interval steps (``steps``, rows of every
    ``step`` call): one per plan, so the planner keeps nothing between calls."""

    def __init__(self, model: StagewiseModel):
        self.model, self.steps = model, 0

    def step(self, x, z, u, i):
        self.steps += z.shape[0]
        return self.model.step(x, z, u, i)


class Trajectory:
    """A rollout of the stage model: stage states ``z`` ``(N + 1, nz)``, controls ``u``
    ``(N, nu)``, residuals ``r`` ``(N, nr)`` and the cost ``J = sum r^2``."""

    def __init__(self, z: np.ndarray, u: np.ndarray, r: np.ndarray):
        self.z, self.u, self.r = z, u, r
        self.cost = float(np.sum(r * r))


class ILQRPlanner(PlanOnce):
    """iLQR on a horizon problem with stages (a :class:`~ppc_flight.core.planner.Planner`)."""

    #: plans against a deadline (module docstring)
    anytime = True

    def __init__(self, problem, config: ILQRConfig = ILQRConfig()):
        self.problem, self.config = problem, config
        self.model = optional_model(problem, "stagewise", "iLQR", "stages with residuals",
                                    "StagewiseModel")
        self.low, self.high = control_box(problem)
        self.n = problem.horizon
        self.metric = np.diag(1.0 / (self.high - self.low) ** 2)

    # ---- the model: rollouts and Jacobians ------------------------------------------------

    def rollout(self, model: CountedSteps, x: np.ndarray, u: np.ndarray,
                ref: Trajectory | None = None, k: np.ndarray | None = None,
                gains: np.ndarray | None = None) -> Trajectory:
        """The stage ``model``'s trajectory from ``x`` under ``u`` ``(N, nu)``, or, with a reference
        trajectory ``ref`` and the gains ``k`` ``(N, nu)``, ``gains`` ``(N, nu, nz)``, under the
        policy ``clip(ref.u + k + gains (z - ref.z))``."""
        m = self.model
        z = np.empty((self.n + 1, m.nz))
        r = np.empty((self.n, m.nr))
        applied = np.empty_like(u)
        z[0] = m.start(x)
        # a policy far from its trajectory can make the aircraft's states overflow: that
        # trajectory's cost is then NaN or inf, and the step is refused like any costlier one
        with np.errstate(invalid="ignore", over="ignore"):
            for i in range(self.n):
                ui = u[i] if ref is None else ref.u[i] + k[i] + gains[i] @ (z[i] - ref.z[i])
                applied[i] = np.clip(ui, self.low, self.high)
                z_next, r_i = model.step(x, z[i][None], applied[i][None], i)
                z[i + 1], r[i] = z_next[0], r_i[0]
            return Trajectory(z, applied, r)

    def jacobians(self, model: CountedSteps, x: np.ndarray, tr: Trajectory):
        """Forward-difference Jacobians along ``tr``: ``A`` ``(N, nz, nz)``, ``B`` ``(N, nz, nu)``,
        ``Rz`` ``(N, nr, nz)``, ``Ru`` ``(N, nr, nu)`` (``A[0]``, ``Rz[0]`` zero: interval 0
        starts from ``x``)."""
        m, nu, h = self.model, self.low.size, self.config.fd_step
        A = np.zeros((self.n, m.nz, m.nz))
        B = np.empty((self.n, m.nz, nu))
        Rz = np.zeros((self.n, m.nr, m.nz))
        Ru = np.empty((self.n, m.nr, nu))
        for i in range(self.n):
            nz = m.nz if i > 0 else 0
            rows = 1 + nz + nu
            z = np.repeat(tr.z[i][None], rows, axis=0)
            u = np.repeat(tr.u[i][None], rows, axis=0)
            dz = h * (1.0 + np.abs(tr.z[i][:nz]))
            du = h * (1.0 + np.abs(tr.u[i]))
            du = np.where(tr.u[i] + du > self.high, -du, du)    # stay inside the box
            z[1 + np.arange(nz), np.arange(nz)] += dz
            u[1 + nz + np.arange(nu), np.arange(nu)] += du
            z_next, r = model.step(x, z, u, i)
            if nz:
                A[i] = ((z_next[1:1 + nz] - z_next[0]) / dz[:, None]).T
                Rz[i] = ((r[1:1 + nz] - r[0]) / dz[:, None]).T
            B[i] = ((z_next[1 + nz:] - z_next[0]) / du[:, None]).T
            Ru[i] = ((r[1 + nz:] - r[0]) / du[:, None]).T
        return A, B, Rz, Ru

    # ---- one iteration ----------------------------------------------------------------------

    def backward(self, tr: Trajectory, A, B, Rz, Ru, mu: float):
        """Gauss-Newton backward pass (module docstring): the gains ``k`` ``(N, nu)`` and ``K``
        ``(N, nu, nz)``, or None if a ``Q_uu`` is not positive definite."""
        nz, nu = self.model.nz, self.low.size
        k = np.zeros((self.n, nu))
        K = np.zeros((self.n, nu, nz))
        vz, vzz = np.zeros(nz), np.zeros((nz, nz))
        for i in range(self.n - 1, -1, -1):
            r = tr.r[i]
            qz = 2.0 * Rz[i].T @ r + A[i].T @ vz
            qu = 2.0 * Ru[i].T @ r + B[i].T @ vz
            qzz = 2.0 * Rz[i].T @ Rz[i] + A[i].T @ vzz @ A[i]
            quu = 2.0 * Ru[i].T @ Ru[i] + B[i].T @ vzz @ B[i] + mu * self.metric
            quz = 2.0 * Ru[i].T @ Rz[i] + B[i].T @ vzz @ A[i]
            held = (((tr.u[i] <= self.low) & (qu > 0.0))
                    | ((tr.u[i] >= self.high) & (qu < 0.0)))
            free = ~held
            if free.any():
                f = np.ix_(free, free)
                if not np.isfinite(quu[f]).all():     # the value function overflowed
                    return None
                try:
                    factor = cho_factor(quu[f])
                except np.linalg.LinAlgError:       # not positive definite
                    return None
                k[i, free] = -cho_solve(factor, qu[free])
                K[i, free] = -cho_solve(factor, quz[free])
            vz = qz + K[i].T @ quu @ k[i] + K[i].T @ qu + quz.T @ k[i]
            vzz = qzz + K[i].T @ quu @ K[i] + K[i].T @ quz + quz.T @ K[i]
            vzz = 0.5 * (vzz + vzz.T)
        return k, K

    def solve(self, model: CountedSteps, x: np.ndarray, u: np.ndarray, iterations: int,
              deadline: float | None = None) -> tuple[Trajectory, dict]:
        """One start: iLQR from ``u`` ``(N, nu)`` for at most ``iterations`` iterations (and no
        iteration begun past ``deadline``, a ``time.perf_counter()`` instant, s).  Returns its
        trajectory and ``{"start_cost" (J of u), "iterations", "accepted", "mu", "converged",
        "first_s"}`` (s from its start to the end of its first iteration; None where that ended
        it)."""
        c = self.config
        began = time.perf_counter()
        tr = self.rollout(model, x, u)
        start_cost, mu, accepted, converged, done = tr.cost, c.mu_initial, 0, False, 0
        first_s = None
        if not np.isfinite(tr.cost):
            # a start the model does not survive (its states overflow) has no Jacobians: it
            # ends at once and counts as one iteration, so such starts cannot loop for free
            return tr, {"start_cost": start_cost, "iterations": 1, "accepted": 0, "mu": mu,
                        "converged": False, "first_s": None}
        for done in range(1, iterations + 1):
            A, B, Rz, Ru = self.jacobians(model, x, tr)
            if not all(np.isfinite(m).all() for m in (A, B, Rz, Ru)):
                break           # the model overflows next to this trajectory: no step from it
            better = None
            for _ in range(c.tries):
                step = self.backward(tr, A, B, Rz, Ru, mu)
                if step is not None:
                    trial = self.rollout(model, x, tr.u, tr, *step)
                    if trial.cost < tr.cost:      # False for a NaN cost
                        better = trial
                        break
                mu *= c.mu_factor
            if better is None:
                break
            decrease = (tr.cost - better.cost) / max(tr.cost, 1e-300)
            tr, accepted = better, accepted + 1
            mu = max(mu / c.mu_factor, c.mu_min)
            if decrease < c.tolerance:
                converged = True
                break
            now = time.perf_counter()
            first_s = now - began if done == 1 else first_s
            if deadline is not None and not fits(deadline, began, done, now):
                break
        return tr, {"start_cost": start_cost, "iterations": done, "accepted": accepted, "mu": mu,
                    "converged": converged, "first_s": first_s}

    def _starts(self, u_init: np.ndarray, rng: np.random.Generator):
        """The starts in order (module docstring), each drawn only when it is asked for."""
        u = np.clip(np.asarray(u_init, dtype=np.float64), self.low, self.high)
        yield u
        sd = self.config.restart_spread * (self.high - self.low)
        for _ in range(self.config.restarts):
            yield np.clip(u + sd * rng.standard_normal(u.shape), self.low, self.high)

    def _cap(self, k: int, used: int, budget: Budget | None, first_s: list[float]) -> int | None:
        """The iteration cap of start ``k`` after the plan's starts took ``used`` iterations (and
        ``first_s``, the time each took to the end of its first iteration, s), or None where
        start ``k`` does not begin (module docstring)."""
        if budget is None:
            left = self.config.iterations - used
            return left if another_start(k, used, left) else None
        if budget.work is not None:
            return budget.work[k] if k < len(budget.work) else None
        if k == 0 or time_for_more(budget.deadline, time.perf_counter(),
                                   float(np.mean(first_s)) if first_s else None, share=1.0):
            return DEADLINE_HEADROOM * self.config.iterations
        return None

    def plan(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
             rng: np.random.Generator, budget: Budget | None = None) -> Plan:
        """iLQR from ``u_init`` ``(N, nu)`` and the further starts while the iterations last
        (with a ``budget``: while time remains, or the logged starts; module docstring), on the
        posterior mean of ``replicates.start``; ``work`` the iterations of each start.
        ``info``: ``cost`` (J of the plan), ``start_cost`` (J of ``u_init``), ``iterations`` over
        all starts, ``best_start``, and per start ``costs``, ``start_iterations``, ``accepted``
        steps, ``mu`` at its end and ``converged``."""
        model = CountedSteps(self.model)
        x = replicates.start.mean()
        deadline = budget.deadline if budget is not None and budget.work is None else None
        used, best, starts, exhausted = 0, None, [], True
        for k, u in enumerate(self._starts(u_init, rng)):
            cap = self._cap(k, used, budget, [r["first_s"] for _, r in starts
                                              if r["first_s"] is not None])
            if cap is None:
                exhausted = False
                break
            tr, record = self.solve(model, x, u, cap, deadline)
            starts.append((tr.cost, record))
            used += record["iterations"]
            if best is None or _finite_cost(tr) < _finite_cost(best[0]):
                best = (tr, k)
        tr, k_best = best
        info = {"cost": tr.cost, "start_cost": starts[0][1]["start_cost"], "iterations": used,
                "best_start": k_best, "costs": [c for c, _ in starts],
                **{key: [r[key] for _, r in starts]
                   for key in ("accepted", "mu", "converged")},
                "start_iterations": [r["iterations"] for _, r in starts]}
        work = tuple(info["start_iterations"])
        return Plan(tr.u.copy(), info, -(-model.steps // self.n), work,
                    exhausted and info["converged"][-1])


def _finite_cost(tr: Trajectory) -> float:
    """``tr.cost``, or inf where it is NaN or inf (a start the model did not survive)."""
    return tr.cost if np.isfinite(tr.cost) else np.inf


def _build(setting, units: int, stack, settings: ILQRConfig):
    """The registry's builder: ``units`` iterations per later plan, ``FIRST_FACTOR`` times as
    many on the first horizon."""
    later = replace(settings, iterations=units)
    first = replace(later, iterations=min(FIRST_FACTOR * units, 10_000))
    first_problem, later_problem = setting.problems
    return baseline(setting, ILQRPlanner(first_problem, first), ILQRPlanner(later_problem, later))


def search(trial, base: ILQRConfig, nu: int) -> dict:
    """iLQR's hyperparameters for ``ppc-flight tune``: the initial regularisation and its
    factor, the steps tried per iteration, the finite-difference step, the stopping tolerance and
    the spread of the further starts (their number is the budget's)."""
    return {"mu_initial": trial.suggest_float("mu_initial", 1e-1, 1e6, log=True),
            "mu_factor": trial.suggest_float("mu_factor", 1.5, 10.0, log=True),
            "tries": trial.suggest_int("tries", 2, 12),
            "fd_step": trial.suggest_float("fd_step", 1e-8, 1e-4, log=True),
            "tolerance": trial.suggest_float("tolerance", 1e-8, 1e-3, log=True),
            "restart_spread": trial.suggest_float("restart_spread", 1e-3, 0.3, log=True)}


#: the registry entry (entry point ``ppc_flight.controllers``)
CONTROLLER = ControllerSpec("ilqr", "iLQR iterations", 1, 1000, _build, settings=ILQRConfig(),
                            requires=("stagewise",), search=search, anytime=True)
