"""Gradient NMPC baseline: a problem's horizon problem by multiple shooting, solved by IPOPT.

Any horizon problem that offers a CasADi model (``problem.symbolic()``, a
:class:`~ppc_flight.core.model.SymbolicModel`; car-hill's in :mod:`ppc_flight.carhill.symbolic`,
the pendulum's in its module) gets it: the same dynamics and the same cost as the SAME planner's
kernel, minus its log-reward,

    min_u  (1/S) sum_s sum_t [ node_cost(x_s,t+1) + running_st ],
    s.t.   x_s,t+1 = F(x_st, u_t, v_st),  x_s0 = x0_s,  u_low <= u_t <= u_high,
           state_low <= x <= state_high  (at the control instants and in the interval's path),

over S scenarios (``scenarios = 1``: the posterior mean with the model's nominal disturbance;
``S > 1``: S particles drawn by weight and S disturbance sequences of the problem, the expected
cost).  Decision variables are the controls and every scenario's states at the control instants;
the states are initialised by a rollout of the warm start ``u_init`` (the controller shifts the
previous solution into it), so ``plan`` keeps nothing between calls.  Hard state bounds are
tightened by ``box_margin`` so that IPOPT's tolerance never lands a plan outside the kernel's box.

Gradient methods find a local optimum: in the 'hard' car from the start, constant guesses
u >= 2.5 (of u_max = 4; all +u_max included) and 1 of 20 uniform random guesses end at the greedy
"push up" plan (log r -316.8 against -242.4), the others (all zeros, u <= 2, the DP plan) at the
back-swing (``experiments/nmpc_carhill.py``).  So a plan spends its iterations on several starts:
``u_init`` first, then the box faces (all ``u_high``, all ``u_low``) and then uniform random
sequences (drawn from ``rng`` as they are needed), at most ``restarts`` after ``u_init``.
The first start always runs (to convergence or ``max_iterations``).  ``plan_iterations`` is the
plan's IPOPT iterations over all its starts (the knob of a compute budget): another start begins
while the iterations left are at least the mean a start has taken so far, capped at the largest
of the caps 1, 2, 3, 4, 6, 8, 11, 16, ... (powers of sqrt 2, rounded) that the iterations left
and ``max_iterations`` allow (IPOPT's cap is fixed when a solver is built, so the planner builds
one per cap).  So a budget smaller than one converged solve gets that solve, and a larger one
spends the rest on further starts instead of idling.  The plan is the lowest-cost feasible
solution of its starts.  With no feasible solution (car-hill's 'paper' reading when the unclamped
true car is already past z = 1, so every plan is rejected; or IPOPT's iteration limit) the plan is
the start's solution of least violation and ``diagnostics["feasible"]`` is False.

**Against a deadline** (:class:`~ppc_flight.core.planner.Budget`) the starts go on while another
fits (:func:`~ppc_flight.core.planner.time_for_more`: the mean time the starts took to their
first iteration, the least a start costs, is left), each to convergence, ``max_iterations`` or
the deadline: IPOPT's own ``max_wall_time`` is fixed when a solver is built, so one solver of
``max_iterations`` carries an iteration callback that asks IPOPT to stop once another iteration
no longer fits before the deadline (read at every iteration, after the first), and the first
start always runs.  The work is the IPOPT iterations of each start, and
``Budget(work=...)`` runs each start with IPOPT's ``max_iter`` its logged count (a solver per
count, built when first asked for): IPOPT is deterministic, and a solve stopped by the callback
after k iterations ends at the iterate that ``max_iter = k`` ends at, so the replay is bit for bit
(the status of a start the deadline stopped is IPOPT's ``User_Requested_Stop``, in the replay
``Maximum_Iterations_Exceeded``).
A plan whose starts ran out and whose last start converged is ``converged``.

F-16: not provided.  What stops it, measured on a 2-core machine with a probe
(``casadi.interpolant`` nodes for all 21 Stevens-Lewis tables of :mod:`ppc_flight.aircraft.tables`
inside a 13-state surrogate, 16 intervals x 16 RK4 steps, so 21 x 16 x 16 x 4 = 21 504 look-ups
per NLP evaluation; the rigid-body trigonometry not included):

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

So the F-16 problem offers no CasADi model.  Its gradient peer is iLQR on its stages with
residuals (:mod:`ppc_flight.baselines.ilqr`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ppc_flight.baselines.planner import PlanOnce, another_start, optional_model
from ppc_flight.core.filter import FilterState
from ppc_flight.core.planner import Budget, Plan, Replicates, fits, time_for_more
from ppc_flight.errors import PPCInputError
from ppc_flight.harness.controllers import ControllerSpec, baseline
from ppc_flight.util.validation import param, validate

#: IPOPT return statuses counted as a solved NLP.
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


#: the most IPOPT iterations per plan a budget may buy
MAX_ITERATIONS = 2000

#: the iteration caps of the starts after the first (module docstring)
START_CAPS = tuple(sorted({round(2 ** (i / 2)) for i in range(23)}))


@dataclass(frozen=True)
class NMPCConfig:
    """IPOPT and scenario settings of :class:`NMPCPlanner`."""

    max_iterations: int = param(200, lo=1, hi=100_000, doc="IPOPT max_iter per start")
    plan_iterations: int = param(200, lo=1, hi=100_000,
                                 doc="IPOPT iterations per plan over all its starts, within "
                                     "which further starts begin (the first always runs; the "
                                     "budget's knob; module docstring)")
    tolerance: float = param(1e-8, lo=0.0, lo_open=True, doc="IPOPT tol")
    scenarios: int = param(1, lo=1, hi=1000,
                           doc="replicates of the expected cost: 1 = the posterior mean with the "
                               "nominal disturbance; S > 1 = S particles drawn by weight, S "
                               "disturbance sequences (drawn from rng)")
    restarts: int = param(1000, lo=0, hi=1000,
                          doc="the most starts after u_init (all u_high, all u_low, then uniform "
                              "random sequences from rng), begun while plan_iterations lasts; "
                              "the lowest-cost feasible plan wins")
    box_margin: float = param(1e-6, lo=0.0,
                              doc="hard state bounds tightened by this")
    feasibility_tol: float = param(1e-6, lo=0.0, lo_open=True,
                                   doc="a solution counts as feasible if no constraint is violated "
                                       "by more than this")
    print_level: int = param(0, lo=0, hi=12, doc="IPOPT print_level (0: silent)")

    def __post_init__(self):
        validate(self)


def casadi():
    """The ``casadi`` module, or a one-line PPCInputError that says how to install it."""
    try:
        import casadi as ca
    except ImportError:
        raise PPCInputError("the NMPC baseline needs CasADi: pip install casadi "
                            "(or pip install 'ppc-flight[baselines]')") from None
    return ca


class NMPCPlanner(PlanOnce):
    """Gradient NMPC on a horizon problem with a CasADi model (a
    :class:`~ppc_flight.core.planner.Planner`).  The NLP and the solver are built once here;
    :meth:`plan` only sets its parameters (initial states, disturbances) and its start."""

    def __init__(self, problem, config: NMPCConfig = NMPCConfig()):
        ca = casadi()
        model = optional_model(problem, "symbolic", "NMPC", "CasADi model", "SymbolicModel")
        self.problem, self.config = problem, config
        n, s_count = problem.horizon, config.scenarios
        nx, nu, nv = problem.nx, problem.nu, problem.nv
        self._n, self._s, self._nu, self._nv = n, s_count, nu, nv
        self._u_low = np.asarray(problem.u_low, dtype=np.float64)
        self._u_high = np.asarray(problem.u_high, dtype=np.float64)
        self._nominal_v = np.asarray(model.nominal_v, dtype=np.float64).reshape(nv)
        m = config.box_margin
        box_lo = np.asarray(model.state_low, dtype=np.float64) + m     # +-inf stay infinite
        box_hi = np.asarray(model.state_high, dtype=np.float64) - m

        f_int, node_cost = model.interval, model.node_cost
        u = ca.SX.sym("u", n * nu)
        x = ca.SX.sym("x", nx, n * s_count)          # column s * n + t: scenario s after interval t
        x0 = ca.SX.sym("x0", nx, s_count)
        v = ca.SX.sym("v", n * nv, s_count)
        cost, gaps, path, rollout = 0.0, [], [], []
        for s in range(s_count):
            xk, xr = x0[:, s], x0[:, s]
            for t in range(n):
                ut, vt = u[t * nu:(t + 1) * nu], v[t * nv:(t + 1) * nv, s]
                x_next, inside, running = f_int(xk, ut, vt)
                node = x[:, s * n + t]
                gaps.append(x_next - node)
                if inside.numel():
                    path.append(inside)
                cost = cost + node_cost(node) + running
                xk = node
                xr = f_int(xr, ut, vt)[0]
                rollout.append(xr)
        cost = cost / s_count
        w = ca.vertcat(u, ca.vec(x))
        par = ca.vertcat(ca.vec(x0), ca.vec(v))
        g = ca.vertcat(*gaps, *path)
        n_path = sum(int(c.numel()) for c in path)
        self._lbg = np.concatenate([np.zeros(nx * n * s_count), np.tile(box_lo, n_path // nx)])
        self._ubg = np.concatenate([np.zeros(nx * n * s_count), np.tile(box_hi, n_path // nx)])
        self._lbx = np.concatenate([np.tile(self._u_low, n), np.tile(box_lo, n * s_count)])
        self._ubx = np.concatenate([np.tile(self._u_high, n), np.tile(box_hi, n * s_count)])
        self._objective = ca.Function("cost", [w, par], [cost])
        self._constraints = ca.Function("g", [w, par], [g])
        self._rollout = ca.Function("rollout", [u, par], [ca.horzcat(*rollout)])
        opts = {"ipopt.tol": config.tolerance, "ipopt.print_level": config.print_level,
                "ipopt.sb": "yes", "print_time": False}
        nlp = {"x": w, "p": par, "f": cost, "g": g}
        top = min(config.max_iterations, config.plan_iterations)
        caps = {c for c in START_CAPS if c < top} | {top, config.max_iterations}
        self._ipopt = lambda cap, **more: ca.nlpsol("nmpc", "ipopt", nlp,
                                                    {**opts, "ipopt.max_iter": cap, **more})
        self._solvers = {c: self._ipopt(c) for c in caps}
        self._clock = deadline_callback(ca, {"x": w.numel(), "g": g.numel(), "p": par.numel()})
        self._timed = self._ipopt(config.max_iterations, iteration_callback=self._clock)
        self._replays = {}          # the solvers of Budget(work=...), by max_iter

    #: plans against a deadline (module docstring)
    anytime = True

    # ---- the NLP's own functions (the tests read these) ------------------------------------

    def _parameters(self, x0: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``x0`` ``(S, nx)`` and disturbances ``v`` ``(S, N * nv)`` -> the NLP parameter
        vector."""
        return np.concatenate([np.asarray(x0, float).ravel(), np.asarray(v, float).ravel()])

    def _start(self, u: np.ndarray, par: np.ndarray) -> np.ndarray:
        """The NLP start: ``u`` ``(N * nu,)`` and every scenario's rollout of it."""
        xs = self._rollout(u, par).full()
        return np.concatenate([u, xs.T.ravel()])

    def _controls(self, u: np.ndarray) -> np.ndarray:
        """``u`` ``(N, nu)`` as the NLP's control vector ``(N * nu,)``."""
        return np.asarray(u, float).reshape(self._n * self._nu)

    def cost(self, x0: np.ndarray, u: np.ndarray, v: np.ndarray | None = None) -> float:
        """The NLP objective of controls ``u`` ``(N, nu)`` with the states of its rollout, from
        ``x0`` ``(S, nx)`` (or ``(nx,)``) under disturbances ``v`` ``(S, N * nv)`` (default
        nominal)."""
        x0, par = self._scenario_parameters(x0, v)
        return float(self._objective(self._start(self._controls(u), par), par).full()[0, 0])

    def violation(self, x0: np.ndarray, u: np.ndarray, v: np.ndarray | None = None) -> float:
        """The largest state-constraint violation of ``u``'s rollout (0: feasible)."""
        x0, par = self._scenario_parameters(x0, v)
        return self._violation(self._start(self._controls(u), par), par, margin=False)

    def _nominal(self, scenarios: int) -> np.ndarray:
        """The nominal disturbance of every interval, ``(scenarios, N * nv)``."""
        return np.tile(self._nominal_v, (scenarios, self._n))

    def _scenario_parameters(self, x0, v):
        x0 = np.atleast_2d(np.asarray(x0, float))
        if v is None:
            v = self._nominal(x0.shape[0])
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
            state = np.arange(lbx.size) >= self._n * self._nu   # not the controls
            lbx = np.where(state & np.isfinite(lbx), lbx - m, lbx)
            ubx = np.where(state & np.isfinite(ubx), ubx + m, ubx)
        over = np.concatenate([lbg - g, g - ubg, lbx - w, w - ubx])
        return float(max(over.max(), 0.0))

    # ---- the Planner ----------------------------------------------------------------------

    def scenarios(self, posterior: FilterState, rng: np.random.Generator):
        """``(x0 (S, nx), v (S, N * nv))``: the posterior mean with the nominal disturbance for
        S = 1; otherwise S particles drawn by weight and S disturbance sequences of the
        problem."""
        if self._s == 1:
            return posterior.mean()[None], self._nominal(1)
        idx = rng.choice(posterior.weights.shape[0], size=self._s, p=posterior.weights)
        v = self.problem.sample_disturbances(self._s, rng)
        return posterior.particles[idx], v.reshape(self._s, self._n * self._nv)

    def _guesses(self, u_init: np.ndarray, rng: np.random.Generator):
        """The starts in order (module docstring), each drawn only when it is asked for."""
        low, high = np.tile(self._u_low, self._n), np.tile(self._u_high, self._n)
        yield np.clip(self._controls(u_init), low, high)
        for r in range(self.config.restarts):
            yield (high, low)[r] if r < 2 else rng.uniform(low, high)

    def _solver(self, k: int, used: int, budget: Budget | None, first_s: list[float]):
        """The solver of start ``k`` after the plan's starts took ``used`` iterations (and
        ``first_s``, the time each took to its first iteration, s), or None where start ``k``
        does not begin (module docstring)."""
        c = self.config
        if budget is None:
            left = min(c.plan_iterations - used, c.max_iterations)
            if not another_start(k, used, left):
                return None
            return self._solvers[c.max_iterations if k == 0 else
                                 max(cap for cap in self._solvers if cap <= left)]
        if budget.work is not None:
            if k >= len(budget.work):
                return None
            cap = budget.work[k]
            if cap not in self._replays:
                self._replays[cap] = self._ipopt(cap)
            return self._replays[cap]
        now = time.perf_counter()
        if k > 0 and not time_for_more(budget.deadline, now,
                                       float(np.mean(first_s)) if first_s else None, share=1.0):
            return None
        self._clock.deadline, self._clock.calls, self._clock.started = budget.deadline, 0, now
        return self._timed

    def plan(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
             rng: np.random.Generator, budget: Budget | None = None) -> Plan:
        """Solve from ``u_init`` ``(N, nu)`` and the further starts while the iterations last
        (with a ``budget``: while time remains, or the logged starts; module docstring) on the
        scenarios of ``replicates.start``; ``evaluations`` counts IPOPT iterations over all
        starts, ``work`` per start.  ``info``:
        ``cost`` of the plan, ``feasible``, ``solved`` (an IPOPT success status),
        ``statuses``/``costs``/``iterations`` per start, ``best_start`` and ``solve_s`` (wall time
        of all starts)."""
        x0, v = self.scenarios(replicates.start, rng)
        par = self._parameters(x0, v)
        t0 = time.perf_counter()
        best, records, used, exhausted, first_s = None, [], 0, True, []
        c = self.config
        for k, guess in enumerate(self._guesses(u_init, rng)):
            solver = self._solver(k, used, budget, first_s)
            if solver is None:
                exhausted = False
                break
            sol = solver(x0=self._start(guess, par), p=par, lbx=self._lbx, ubx=self._ubx,
                         lbg=self._lbg, ubg=self._ubg)
            stats = solver.stats()
            w = sol["x"].full().ravel()
            rec = {"status": stats["return_status"], "iterations": int(stats["iter_count"]),
                   "cost": float(sol["f"]), "violation": self._violation(w, par)}
            rec["feasible"] = rec["violation"] <= c.feasibility_tol
            records.append(rec)
            used += rec["iterations"]
            if solver is self._timed and self._clock.first_s is not None:
                first_s.append(self._clock.first_s)
            key = (not rec["feasible"], rec["cost"] if rec["feasible"] else rec["violation"])
            if best is None or key < best[0]:
                best = (key, k, w)
        _, k_best, w = best
        u = np.clip(w[:self._n * self._nu].reshape(self._n, self._nu), self._u_low, self._u_high)
        chosen = records[k_best]
        info = {"cost": chosen["cost"], "feasible": chosen["feasible"],
                "solved": chosen["status"] in SOLVED, "best_start": k_best,
                "statuses": [r["status"] for r in records], "costs": [r["cost"] for r in records],
                "iterations": [r["iterations"] for r in records],
                "solve_s": time.perf_counter() - t0}
        work = tuple(r["iterations"] for r in records)
        return Plan(u, info, sum(work), work, exhausted and records[-1]["status"] in SOLVED)


def deadline_callback(ca, sizes: dict[str, int]):
    """An IPOPT iteration callback (a ``casadi.Callback`` on the solver's outputs, ``sizes`` the
    lengths of ``x``, ``g`` and ``p``) that asks IPOPT to stop once the ``time.perf_counter()``
    instant ``deadline`` (s; attribute) leaves no room for another iteration
    (:func:`~ppc_flight.core.planner.fits`, the iterations timed from the first call), from its
    second call on (``calls``; IPOPT calls it at iteration 0 and after every iteration).  The
    caller sets both, and ``started`` (the instant the solve is called), before each solve; the
    callback keeps ``first_s``, the time from ``started`` to the end of the first iteration (the
    least a start costs; None until then)."""
    n = {"x": sizes["x"], "lam_x": sizes["x"], "g": sizes["g"], "lam_g": sizes["g"], "f": 1,
         "lam_p": sizes["p"]}

    class Deadline(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.deadline, self.calls, self.first = float("inf"), 0, 0.0
            self.started, self.first_s = 0.0, None
            self.construct("nmpc_deadline", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "stop"

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(n[ca.nlpsol_out(i)], 1)

        def eval(self, arg):
            now = time.perf_counter()
            self.calls += 1
            if self.calls == 1:
                self.first, self.first_s = now, None
            elif self.calls == 2:
                self.first_s = now - self.started
            return [int(not fits(self.deadline, self.first, self.calls - 1, now))]

    return Deadline()


def _build(setting, units: int, stack, settings: NMPCConfig):
    """The registry's builder: ``units`` IPOPT iterations per plan over its starts (the first
    horizon alike)."""
    config = replace(settings, plan_iterations=units)
    first, later = setting.problems
    planner = NMPCPlanner(first, config)
    return baseline(setting, planner, planner if later is first else NMPCPlanner(later, config))


def search(trial, base: NMPCConfig, nu: int) -> dict:
    """NMPC's hyperparameters for ``ppc-flight tune``: IPOPT's tolerance and the scenarios of the
    expected cost (1: the mean).  The number of starts is the budget's (``plan_iterations``)."""
    return {"tolerance": trial.suggest_float("tolerance", 1e-8, 1e-2, log=True),
            "scenarios": trial.suggest_int("scenarios", 1, 8, log=True)}


#: the registry entry (entry point ``ppc_flight.controllers``).  The iterations a budget buys go
#: to further starts once the first converges, so the step time grows with them; the knob is
#: bounded so that a calibration cannot pick an unbounded one
CONTROLLER = ControllerSpec("nmpc", "IPOPT iterations", 1, MAX_ITERATIONS, _build,
                            settings=NMPCConfig(), requires=("symbolic",), check=casadi,
                            search=search, counts_rollouts=False, anytime=True)
