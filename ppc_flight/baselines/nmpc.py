"""Gradient NMPC baseline: the car-hill horizon problem by multiple shooting, solved by IPOPT.

The same problem as the SAME planner's (:class:`~ppc_flight.carhill.problem.CarHorizon`): N control
intervals of ``substeps`` Euler steps of (20) (:mod:`ppc_flight.carhill.symbolic`, from the
problem's own :class:`~ppc_flight.carhill.dynamics.CarParams`), and the cost is minus the
log-reward (21),

    min_u  (1/S) sum_s sum_t [ e_st' Q e_st + penalty_st ],   e_st = x_st - x_goal,
    s.t.   x_s,t+1 = F(x_st, u_t, v_st),  x_s0 = x0_s,  |u_t| <= u_max,

over S scenarios (``scenarios = 1``: the posterior mean with the nominal friction; ``S > 1``: S
particles drawn by weight and S friction sequences, the expected cost).  Decision variables are the
controls and every scenario's states at the control instants; the states are initialised by a
rollout of the warm start ``u_init`` (the controller shifts the previous solution into it), so
``plan`` keeps nothing between calls.

The state box, per the config's reading (``reward.constraint``; ``reward.box = "open_top"`` drops
``z <= z_hi``):

* ``"reject"`` (log r = -inf outside): hard constraints on the state after *every* Euler step (the
  kernel rejects on any of them), tightened by ``box_margin`` so that IPOPT's tolerance never lands
  a plan outside the kernel's box;
* ``"penalty"``: the kernel's own term ``penalty_weight * (ez^2 + ezd^2)`` per Euler step, in the
  cost (a squared hinge, continuously differentiable);
* ``"clamp"`` (the box is a wall): hard constraints as for ``"reject"``, so plans never touch the
  wall (on such plans the clamped and unclamped rewards are equal; plans that slide along the wall
  are excluded, which is conservative);
* ``"none"``: no state constraints.

The control box is a variable bound.  Gradient methods find a local optimum: in the 'hard' car
from the start, constant guesses u >= 2.5 (of u_max = 4; all +u_max included) and 1 of 20 uniform
random guesses end at the greedy "push up" plan (log r -316.8 against -242.4), the others (all
zeros, u <= 2, the DP plan) at the back-swing (``experiments/nmpc_carhill.py``).  ``restarts``
adds starts from the box faces (all ``+u_max``, all ``-u_max``) and then from uniform random
sequences (drawn from ``rng``); the plan is the lowest-cost feasible solution.  With no feasible
solution (the 'paper' reading when the unclamped true car is already past z = 1, so every plan
is rejected; or IPOPT's iteration limit) the plan is the start's solution of least violation and
``diagnostics["feasible"]`` is False.

F-16 (assessed for 10 minutes, not built).  What stops it, measured on this 2-core machine with a
probe (``casadi.interpolant`` nodes for all 21 Stevens-Lewis tables of
:mod:`ppc_flight.aircraft.tables` inside a 13-state surrogate, 16 intervals x 16 RK4 steps, so
21 x 16 x 16 x 4 = 21 504 look-ups per NLP evaluation; the rigid-body trigonometry not included):

* cost: building the graph 1.4-1.5 s; one objective + gradient 11 ms (``linear``) / 17 ms
  (``bspline``); one exact Hessian of the single-shooting chain 156 / 270 ms (multiple shooting
  makes it block-sparse, cheaper by a factor not measured).  At IPOPT's 20-50 iterations that is
  3-14 s per plan against a 0.32 s control interval (L-BFGS: 100+ iterations of ~15 ms, still
  1.5 s or more);
* convergence: ``linear`` interpolants are the book's linear interpolation, but their derivatives
  jump at every table breakpoint (5 deg of alpha, 12 deg of elevator, 10 deg of beta) and their
  second derivatives are mostly zero, so Newton and quasi-Newton models are wrong across a cell
  edge; ``bspline`` is smooth but a different aircraft (cubic fits of the tables, with
  overshoot), so NMPC would not plan on the same problem;
* the reward: terrain following scores clearance over a DEM raster, a further (large) 2-D
  interpolant with the same kink problem, and the off-DEM penalty is discontinuous.

So the comparison on the F-16 runs PPC, MPPI and CEM only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ppc_flight.baselines.planner import PlanResult
from ppc_flight.carhill import dynamics, symbolic
from ppc_flight.core.filter import FilterState
from ppc_flight.util.validation import param, validate

#: IPOPT return statuses counted as a solved NLP.
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class NMPCConfig:
    """IPOPT and scenario settings of :class:`NMPCPlanner`."""

    max_iterations: int = param(200, lo=1, hi=100_000, doc="IPOPT max_iter per start")
    tolerance: float = param(1e-8, lo=0.0, lo_open=True, doc="IPOPT tol")
    scenarios: int = param(1, lo=1, hi=1000,
                           doc="replicates of the expected cost: 1 = the posterior mean with the "
                               "nominal friction; S > 1 = S particles drawn by weight, S friction "
                               "sequences (drawn from rng)")
    restarts: int = param(0, lo=0, hi=1000,
                          doc="extra starts after u_init: all +u_max, all -u_max, then uniform "
                              "random sequences (from rng); the lowest-cost feasible plan wins")
    box_margin: float = param(1e-6, lo=0.0,
                              doc="hard state constraints ('reject', 'clamp') tightened by this")
    feasibility_tol: float = param(1e-6, lo=0.0, lo_open=True,
                                   doc="a solution counts as feasible if no constraint is violated "
                                       "by more than this")
    print_level: int = param(0, lo=0, hi=12, doc="IPOPT print_level (0: silent)")

    def __post_init__(self):
        validate(self)


class NMPCPlanner:
    """Gradient NMPC on a car-hill :class:`~ppc_flight.carhill.problem.CarHorizon` (a
    :class:`~ppc_flight.baselines.planner.Planner`).  The NLP and the solver are built once here;
    :meth:`plan` only sets its parameters (initial states, frictions) and its start."""

    def __init__(self, problem, config: NMPCConfig = NMPCConfig()):
        ca = symbolic.casadi()
        self.problem, self.config = problem, config
        p = problem.params
        n, s_count = problem.horizon, config.scenarios
        self._n, self._s = n, s_count
        self._u_low, self._u_high = float(problem.u_low[0]), float(problem.u_high[0])
        self._nominal_friction = float(problem.config.model.friction_mean)
        hard = p.bound_mode in (dynamics.BOUND_REJECT, dynamics.BOUND_CLAMP)
        penalised = p.bound_mode == dynamics.BOUND_PENALTY
        m = config.box_margin if hard else 0.0
        box_lo = np.array([p.z_lo + m, p.zdot_lo + m]) if hard else np.full(2, -np.inf)
        box_hi = np.array([p.z_hi - m, p.zdot_hi - m]) if hard else np.full(2, np.inf)

        f_int = symbolic.interval_function(p)
        u = ca.SX.sym("u", n)
        x = ca.SX.sym("x", 2, n * s_count)          # column s * n + t: scenario s after interval t
        x0 = ca.SX.sym("x0", 2, s_count)
        v = ca.SX.sym("v", n, s_count)
        goal = ca.DM([p.goal_z, p.goal_zdot])
        q = ca.DM([p.q_z, p.q_zdot])
        cost, gaps, path, rollout = 0.0, [], [], []
        for s in range(s_count):
            xk, xr = x0[:, s], x0[:, s]
            for t in range(n):
                x_next, subs, pen = f_int(xk, u[t], v[t, s])
                node = x[:, s * n + t]
                gaps.append(x_next - node)
                if hard and p.substeps > 1:
                    path.append(ca.vec(subs[:, :-1]))
                e = node - goal
                cost = cost + ca.dot(q, e * e) + (pen if penalised else 0.0)
                xk = node
                xr = f_int(xr, u[t], v[t, s])[0]
                rollout.append(xr)
        cost = cost / s_count
        w = ca.vertcat(u, ca.vec(x))
        par = ca.vertcat(ca.vec(x0), ca.vec(v))
        g = ca.vertcat(*gaps, *path)
        n_path = sum(int(c.numel()) for c in path)
        self._lbg = np.concatenate([np.zeros(2 * n * s_count), np.tile(box_lo, n_path // 2)])
        self._ubg = np.concatenate([np.zeros(2 * n * s_count), np.tile(box_hi, n_path // 2)])
        self._lbx = np.concatenate([np.full(n, self._u_low), np.tile(box_lo, n * s_count)])
        self._ubx = np.concatenate([np.full(n, self._u_high), np.tile(box_hi, n * s_count)])
        self._objective = ca.Function("cost", [w, par], [cost])
        self._constraints = ca.Function("g", [w, par], [g])
        self._rollout = ca.Function("rollout", [u, par], [ca.horzcat(*rollout)])
        opts = {"ipopt.max_iter": config.max_iterations, "ipopt.tol": config.tolerance,
                "ipopt.print_level": config.print_level, "ipopt.sb": "yes", "print_time": False}
        self._solver = ca.nlpsol("nmpc", "ipopt", {"x": w, "p": par, "f": cost, "g": g}, opts)

    # ---- the NLP's own functions (the tests read these) ------------------------------------

    def _parameters(self, x0: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``x0`` ``(S, 2)`` and frictions ``v`` ``(S, N)`` -> the NLP parameter vector."""
        return np.concatenate([np.asarray(x0, float).ravel(), np.asarray(v, float).ravel()])

    def _start(self, u: np.ndarray, par: np.ndarray) -> np.ndarray:
        """The NLP start: ``u`` ``(N,)`` and every scenario's rollout of it."""
        xs = self._rollout(u, par).full()
        return np.concatenate([u, xs.T.ravel()])

    def cost(self, x0: np.ndarray, u: np.ndarray, v: np.ndarray | None = None) -> float:
        """The NLP objective of controls ``u`` ``(N, 1)`` with the states of its rollout, from
        ``x0`` ``(S, 2)`` (or ``(2,)``) under frictions ``v`` ``(S, N)`` (default nominal)."""
        x0, par = self._scenario_parameters(x0, v)
        u = np.asarray(u, float).reshape(self._n)
        return float(self._objective(self._start(u, par), par).full()[0, 0])

    def violation(self, x0: np.ndarray, u: np.ndarray, v: np.ndarray | None = None) -> float:
        """The largest state-constraint violation of ``u``'s rollout (0: feasible)."""
        x0, par = self._scenario_parameters(x0, v)
        u = np.asarray(u, float).reshape(self._n)
        return self._violation(self._start(u, par), par, margin=False)

    def _scenario_parameters(self, x0, v):
        x0 = np.atleast_2d(np.asarray(x0, float))
        if v is None:
            v = np.full((x0.shape[0], self._n), self._nominal_friction)
        if x0.shape[0] != self._s:
            raise ValueError(f"x0 has {x0.shape[0]} scenarios, the planner {self._s}")
        return x0, self._parameters(x0, v)

    def _violation(self, w, par, *, margin=True) -> float:
        g = self._constraints(w, par).full().ravel()
        lbg, ubg, lbx, ubx = self._lbg, self._ubg, self._lbx, self._ubx
        if not margin:   # the kernel's box itself, without the safety margin
            m = self.config.box_margin
            path = lbg != ubg                              # not the shooting gaps
            lbg, ubg = np.where(path, lbg - m, lbg), np.where(path, ubg + m, ubg)
            state = np.arange(lbx.size) >= self._n        # not the controls
            lbx = np.where(state & np.isfinite(lbx), lbx - m, lbx)
            ubx = np.where(state & np.isfinite(ubx), ubx + m, ubx)
        over = np.concatenate([lbg - g, g - ubg, lbx - w, w - ubx])
        return float(max(over.max(), 0.0))

    # ---- the Planner ----------------------------------------------------------------------

    def scenarios(self, posterior: FilterState, rng: np.random.Generator):
        """``(x0 (S, 2), v (S, N))``: the posterior mean with the nominal friction for S = 1;
        otherwise S particles drawn by weight and S friction sequences of the problem."""
        if self._s == 1:
            return posterior.mean()[None], np.full((1, self._n), self._nominal_friction)
        idx = rng.choice(posterior.weights.shape[0], size=self._s, p=posterior.weights)
        return posterior.particles[idx], self.problem.sample_disturbances(self._s, rng)[:, :, 0]

    def _guesses(self, u_init: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
        guesses = [np.clip(np.asarray(u_init, float).reshape(self._n), self._u_low, self._u_high)]
        faces = [np.full(self._n, self._u_high), np.full(self._n, self._u_low)]
        for r in range(self.config.restarts):
            guesses.append(faces[r] if r < 2 else rng.uniform(self._u_low, self._u_high, self._n))
        return guesses

    def plan(self, u_init: np.ndarray, posterior: FilterState, y: np.ndarray,
             rng: np.random.Generator) -> PlanResult:
        """Solve from ``u_init`` ``(N, 1)`` (and the restarts); ``evaluations`` counts IPOPT
        iterations over all starts.  ``diagnostics``: ``cost`` of the plan, ``feasible``,
        ``solved`` (an IPOPT success status), ``statuses``/``costs``/``iterations`` per start,
        ``best_start`` and ``solve_s`` (wall time of all starts)."""
        x0, v = self.scenarios(posterior, rng)
        par = self._parameters(x0, v)
        t0 = time.perf_counter()
        best, records = None, []
        for k, guess in enumerate(self._guesses(u_init, rng)):
            sol = self._solver(x0=self._start(guess, par), p=par, lbx=self._lbx, ubx=self._ubx,
                               lbg=self._lbg, ubg=self._ubg)
            stats = self._solver.stats()
            w = sol["x"].full().ravel()
            rec = {"status": stats["return_status"], "iterations": int(stats["iter_count"]),
                   "cost": float(sol["f"]), "violation": self._violation(w, par)}
            rec["feasible"] = rec["violation"] <= self.config.feasibility_tol
            records.append(rec)
            key = (not rec["feasible"], rec["cost"] if rec["feasible"] else rec["violation"])
            if best is None or key < best[0]:
                best = (key, k, w)
        _, k_best, w = best
        u = np.clip(w[:self._n], self._u_low, self._u_high)[:, None]
        chosen = records[k_best]
        diag = {"cost": chosen["cost"], "feasible": chosen["feasible"],
                "solved": chosen["status"] in SOLVED, "best_start": k_best,
                "statuses": [r["status"] for r in records], "costs": [r["cost"] for r in records],
                "iterations": [r["iterations"] for r in records],
                "solve_s": time.perf_counter() - t0}
        return PlanResult(u=u, evaluations=sum(r["iterations"] for r in records), diagnostics=diag)
