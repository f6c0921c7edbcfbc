"""The batched model contract of PPC (paper Sections 2-3).

A problem plugs into the core by providing two small objects, never one particle at a time:

* a :class:`StateSpaceModel` -- the controlled hidden-Markov model (1)-(2): the prior ``p(x_0)``,
  the transition ``p(x_k | x_{k-1}, u_{k-1})`` (3) and the observation likelihood ``p(y_k | x_k)``
  (5), all over a leading batch axis ``(B, nx)``;
* a :class:`HorizonProblem` -- what the SAME planner needs for one planning horizon of N control
  intervals: the disturbance prior ``p(v)`` (11), the control box, and the horizon log-reward
  ``log r(c, u)`` of replicates ``c = (x_k, v)`` under one control trajectory ``u`` (10).

The log-reward is supplied as a numba ``@njit`` kernel with the fixed signature ::

    kernel(x0 (B, nx) float64, v (B, N, nv) float64, u (N, nu) float64,
           params, memo, out (B,) float64) -> None

that writes ``log r(c_b, u)`` into ``out[b]``.  ``params`` is any numba-compatible, picklable
structure the kernel understands (a module-level ``typing.NamedTuple`` of scalars and arrays;
:func:`~ppc_flight.util.kernel_params.kernel_params` derives one from a validated config):
it carries every number the kernel needs, so that problems with different settings share one
compiled kernel and a worker process can rebuild the problem from a pickle.  The kernel never
writes into ``params``.  ``memo`` is scratch space the kernel may keep results in between calls
(``problem.new_memo()``; :func:`no_memo` for a problem that keeps none); it belongs to whoever
calls the kernel (each evaluator, each pool worker has its own), and a kernel must return exactly
what it would return with a fresh memo.  A state constraint handled by rejection writes ``-inf``.

A problem may also offer ``kernel_each``, the same log-reward with a control trajectory per
replicate ::

    kernel_each(x0 (B, nx), v (B, N, nv), u (K, N, nu), which (B,) int64, params, memo, out (B,))

writing ``log r(c_b, u[which[b]])`` into ``out[b]``, each row exactly (bit for bit) what
``kernel`` gives that row alone under ``u[which[b]]``.  The in-process evaluator then gathers the
evaluations of a whole SAME iteration, every chain's, into one call
(:func:`~ppc_flight.core.same_kernels.run_block_batched`): a cheap kernel overlaps or vectorises
rows that would otherwise be evaluated one short call after another.

A problem whose kernel can use a second core may also offer :meth:`HorizonProblem.anticipation`
(:class:`Anticipation`): helper threads that compute, into the memo, what the kernel will be
asked for next (:mod:`ppc_flight.core.taskboard`).

A problem whose dynamics and reward can be written in CasADi symbols may offer
``symbolic() -> SymbolicModel`` (:class:`SymbolicModel`): the same horizon problem for gradient
NMPC (:mod:`ppc_flight.baselines.nmpc`), equal to the kernel to rounding.

A problem whose reward is a sum of squares over its control instants may offer
``stagewise() -> StagewiseModel`` (:class:`StagewiseModel`): the horizon one interval at a time,
with the residuals of each instant, for Gauss-Newton methods (iLQR,
:mod:`ppc_flight.baselines.ilqr`).

:func:`check_problem` checks a horizon problem against this contract before any core code is
compiled (the evaluators and every controller's :class:`~ppc_flight.core.setting.Setting` call it):
a kernel that is not a numba function, parameters numba cannot pass, wrong shapes, or a kernel
that does not compile for the contract's arguments are one line naming the problem, the function
and what is wrong (:class:`ProblemContractError`), not a numba traceback from inside the core.

:func:`check_optional_model` measures an optional model against the kernel on random draws (its
:class:`ModelGap`): the largest gap of the horizon log-reward, relative, below one unit of
log-reward absolute.  A model that is beyond rounding (:data:`ROUNDING_GAP`) must say so
(``approximate=True``: a soft box, a smooth stand-in for a kink, the exact rollout of a kernel
that approximates), else the check is a ProblemContractError; the harness runs it before any run
of a controller that plans on the model and reports the gap of an approximate one.

**The log-reward's scale is an inverse temperature.**  SAME samples ``u`` from a target
proportional to ``r(c, u)^rho`` (paper (16)), so multiplying a log-reward by ``a`` acts as the
schedule ``a * rho``.  A log-reward of a few units per horizon near the optimum (car-hill:
``e'Qe`` summed over 20 instants) suits the paper's schedules (rho up to 40) and steps; one that
is 1000 times larger concentrates the target before the chain has found the optimum (a random walk
stuck where it started), one 1000 times smaller never concentrates it.  Scale a new problem's
reward so that plans one proposal step apart differ by about one unit of log-reward at rho = 1.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ppc_flight.errors import PPCInputError
from ppc_flight.util.jit import kernel


@runtime_checkable
class StateSpaceModel(Protocol):
    """Controlled state-space model (1)-(2) over a batch of particles.

    Attributes: ``nx`` (state dimension), ``nu`` (control dimension).
    """

    nx: int
    nu: int

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` draws of ``x_0 ~ p(x_0)``, shape ``(n, nx)``."""

    def sample_transition(self, x: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw ``x_k ~ p(x_k | x_{k-1} = x[b], u_{k-1} = u)`` (3) for each row; ``x`` is ``(B, nx)``,
        ``u`` is ``(nu,)``; returns ``(B, nx)``."""

    def log_likelihood(self, y: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``log p(y | x[b])`` (5) for each row; ``y`` is ``(ny,)``, ``x`` is ``(B, nx)``; returns ``(B,)``."""


@runtime_checkable
class HorizonProblem(Protocol):
    """One planning horizon of N control intervals, for the SAME planner.

    Attributes: ``horizon`` (N), ``nx``, ``nu``, ``nv`` (disturbances per interval), ``u_low`` and
    ``u_high`` (``(nu,)`` control box, enforced by rejection, paper Section 4), ``kernel`` (the njit
    log-reward kernel above), ``params`` (its parameter structure) and :meth:`new_memo` (its memo
    factory).
    """

    horizon: int
    nx: int
    nu: int
    nv: int
    u_low: np.ndarray
    u_high: np.ndarray
    kernel: Any
    params: Any

    def sample_disturbances(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` draws of ``v = v_{k+1:k+N} ~ p(v)`` (11), shape ``(n, N, nv)``."""

    def new_memo(self) -> Any:
        """A fresh, empty ``memo`` for the kernel (:func:`no_memo` if it keeps none)."""

    # optional (module docstring): ``kernel_each``, the kernel with a control trajectory per
    # replicate; ``def anticipation(self) -> Anticipation | None``;
    # ``def symbolic(self) -> SymbolicModel``; ``def stagewise(self) -> StagewiseModel``


class Anticipation(NamedTuple):
    """A problem's helper-thread protocol (:class:`~ppc_flight.core.evaluators.InProcessEvaluator`).

    ``kernel(x0, v, u, guesses, n_guesses, bound, params, memo)`` (njit) is called by
    :func:`~ppc_flight.core.same_kernels.run_block` before each control evaluation of a single
    chain resting at ``u`` (N, nu) with replicates ``x0`` (B, nx), ``v`` (B, N, nv):
    ``guesses[:n_guesses]`` (G, N, nu) are the controls the chain most likely evaluates next,
    earliest first, each move taken to end as most such moves did so far (the first is the one
    about to be evaluated, and ``bound``, an
    :class:`~ppc_flight.core.same_kernels.AcceptanceBound`, decides its move: the log-reward kernel
    may return -inf for that evaluation once :func:`~ppc_flight.core.same_kernels.rejected_by`
    proves the move rejected).  It may post them to the memo's
    :class:`~ppc_flight.core.taskboard.TaskBoard` (``board(memo)``), whose tasks
    ``helper(params, memo)`` (njit, ``nogil``) computes on each helper thread until the board's stop
    flag is set.  The log-reward kernel then uses a finished task instead of computing it, so the
    results are exactly those without helpers.  ``depth`` is G, the most guesses one call
    receives.
    """

    kernel: Any
    helper: Any
    board: Callable[[Any], Any]
    depth: int


class SymbolicModel(NamedTuple):
    """A horizon problem in CasADi symbols, for gradient NMPC (optional ``problem.symbolic()``).

    ``interval``, a ``casadi.Function`` ``(x (nx), u (nu), v (nv)) -> (x_next (nx), path (P),
    running)``: one control interval from ``x`` under the held ``u`` and the disturbance ``v``;
    ``path`` the states inside the interval (``P`` a multiple of nx, possibly 0) that the hard
    state bounds also apply to; ``running`` the interval's cost besides ``node_cost``.
    ``node_cost``, a ``casadi.Function`` ``x (nx) -> cost``: the cost of the state at the control
    instant that ends an interval.  Minus the kernel's log-reward of one replicate is
    ``sum_t node_cost(x_t+1) + running_t`` (to rounding).  ``state_low``, ``state_high`` ``(nx,)``:
    hard bounds on every state at the control instants and in ``path`` (+-inf: none; a kernel
    that rejects outside its box has them).  ``nominal_v`` ``(nv,)``: the disturbance of the
    single-scenario NLP (e.g. the mean friction).  ``approximate``: the model differs from the
    kernel on purpose (a soft box, a smooth stand-in for a kink) rather than equalling it to
    rounding; its measured gap is reported (:func:`check_optional_model`).
    """

    interval: Any
    node_cost: Any
    state_low: np.ndarray
    state_high: np.ndarray
    nominal_v: np.ndarray
    approximate: bool = False


class StagewiseModel(NamedTuple):
    """A horizon problem one control interval at a time, with its reward as residuals (optional
    ``problem.stagewise()``), for Gauss-Newton methods.

    The **stage state** ``z`` ``(nz,)`` is what changes along the horizon; what stays (model
    parameters, time origin) is read from the replicate's state ``x`` ``(nx,)``.
    ``start(x) -> z (nz,)``: the stage state of ``x`` at the horizon's start.
    ``step(x, z (B, nz), u (B, nu), i) -> (z_next (B, nz), r (B, nr))``: interval ``i`` (0-based)
    from each row's stage state under its held control, and the residuals ``r`` of the control
    instant it ends at.  Over a trajectory, ``sum_i sum_j r_ij^2`` is minus the kernel's
    log-reward of the replicate ``(x, v = 0)`` (to rounding).  The first interval starts from
    ``x`` itself, whatever ``z`` says.  ``names`` ``(nr,)`` label the residuals.  ``approximate``:
    the residuals differ from the kernel on purpose rather than equal it to rounding (as
    :attr:`SymbolicModel.approximate`).
    """

    nz: int
    nr: int
    start: Callable[[np.ndarray], np.ndarray]
    step: Callable[..., tuple[np.ndarray, np.ndarray]]
    names: tuple[str, ...]
    approximate: bool = False


@kernel(cache=False)
def no_anticipation(x0, v, u, guesses, n_guesses, bound, params, memo):
    """The :attr:`Anticipation.kernel` of a problem without helpers: does nothing.  Not cached on
    disk: its signatures hold each problem's ``params`` type, and a cache index naming a problem's
    module could not be read where that module is not installed."""


def no_memo() -> np.ndarray:
    """The ``memo`` of a kernel that keeps nothing between calls: an empty float64 array."""
    return np.empty(0)


def log_reward(problem: HorizonProblem, x0: np.ndarray, v: np.ndarray, u: np.ndarray,
               memo: Any = None) -> np.ndarray:
    """``log r(c_b, u)`` for replicates ``c_b = (x0[b], v[b])``: ``x0`` ``(B, nx)``, ``v`` ``(B, N, nv)``,
    ``u`` ``(N, nu)``; returns ``(B,)``.  A convenience around ``problem.kernel``; ``memo`` is the
    caller's (``problem.new_memo()``), a fresh one by default."""
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    v = np.ascontiguousarray(v, dtype=np.float64)
    u = np.ascontiguousarray(u, dtype=np.float64)
    out = np.empty(x0.shape[0])
    problem.kernel(x0, v, u, problem.params, problem.new_memo() if memo is None else memo, out)
    return out


class ProblemContractError(PPCInputError):
    """A horizon problem does not meet the kernel contract (module docstring)."""


def _describe(obj) -> str:
    return getattr(obj, "__qualname__", None) or type(obj).__name__


def _numba_type(value, what: str, owner: str) -> None:
    """``value`` can be passed to a compiled function, else a ProblemContractError."""
    import numba

    try:
        numba_type = numba.typeof(value)
    except (ValueError, TypeError):
        numba_type = None
    if numba_type is None or getattr(numba_type, "reflected", False) \
            or isinstance(numba_type, numba.types.PyObject):
        raise ProblemContractError(
            f"{owner}: {what} is a {type(value).__name__}, which numba cannot pass to a compiled "
            f"kernel; use a module-level typing.NamedTuple of scalars and arrays")


def check_problem(problem: HorizonProblem) -> None:
    """``problem`` meets the contract of the module docstring, else one
    :class:`ProblemContractError` line naming what is wrong.  Calls the kernel once on two
    replicates of zeros (compiling the problem's own kernel, nothing of the core)."""
    from numba.core.dispatcher import Dispatcher
    from numba.core.errors import NumbaError

    owner = f"problem {type(problem).__name__}"
    for name in ("horizon", "nx", "nu", "nv"):
        value = getattr(problem, name, None)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ProblemContractError(f"{owner}: {name} = {value!r} must be an integer >= 1")
    n, nx, nu, nv = problem.horizon, problem.nx, problem.nu, problem.nv
    for name in ("u_low", "u_high"):
        value = np.asarray(getattr(problem, name, None), dtype=np.float64)
        if value.shape != (nu,):
            raise ProblemContractError(f"{owner}: {name} has shape {value.shape}, expected "
                                       f"(nu,) = ({nu},)")
    if np.any(np.asarray(problem.u_low) > np.asarray(problem.u_high)):
        raise ProblemContractError(f"{owner}: u_low = {problem.u_low!r} exceeds u_high = "
                                   f"{problem.u_high!r}")
    kernels = [("kernel", problem.kernel)]
    if getattr(problem, "kernel_each", None) is not None:
        kernels.append(("kernel_each", problem.kernel_each))
    for name, fn in kernels:
        if not isinstance(fn, Dispatcher):
            raise ProblemContractError(
                f"{owner}: {name} {_describe(fn)} is not a numba function; compile it with "
                f"@ppc_flight.util.jit.kernel (numba.njit)")
    _numba_type(problem.params, "params", owner)
    memo = problem.new_memo()
    _numba_type(memo, "new_memo()", owner)
    v = np.asarray(problem.sample_disturbances(2, np.random.default_rng(0)))
    if v.shape != (2, n, nv):
        raise ProblemContractError(f"{owner}: sample_disturbances(2, rng) has shape {v.shape}, "
                                   f"expected (n, N, nv) = (2, {n}, {nv})")
    u = np.clip(np.zeros((n, nu)), problem.u_low, problem.u_high)
    out = np.zeros(2)
    try:
        problem.kernel(np.zeros((2, nx)), np.ascontiguousarray(v, dtype=np.float64), u,
                       problem.params, memo, out)
    except NumbaError as e:
        lines = [line.strip() for line in str(e).splitlines() if line.strip()]
        reason = next((line for line in lines if not line.startswith("Failed in")), "")
        where = next((line for line in lines if line.startswith("File ")), "")
        raise ProblemContractError(
            f"{owner}: kernel {_describe(problem.kernel.py_func)} does not compile for the "
            f"contract's arguments (x0 (2, {nx}), v (2, {n}, {nv}), u ({n}, {nu}) float64, "
            f"params, memo, out (2,) float64): {reason}" + (f" ({where})" if where else "")
        ) from None


#: the largest gap of an optional model to the kernel that counts as rounding: float64 sums of a
#: horizon's terms in another order differ by ~1e-15 relative and a chaotic horizon amplifies that
#: to ~1e-12 at most, while a soft box or a reward off by a factor 1.0001 is 1e-4 or more
ROUNDING_GAP = 1e-6

#: below this magnitude of log-reward the gap is measured absolutely: one unit of log-reward is
#: what a plan's scale at rho = 1 resolves (module docstring), so 1e-6 of it is rounding
GAP_FLOOR = 1.0

#: the random draws (x0, v, u) an optional model is compared on
GAP_DRAWS = 32

#: what each optional model is, for messages
MODEL_KINDS = {"symbolic": "SymbolicModel", "stagewise": "StagewiseModel"}


class ModelGap(NamedTuple):
    """An optional model measured against the kernel (:func:`check_optional_model`): the
    ``model`` (``"symbolic"``, ``"stagewise"``), the largest relative ``gap`` of the horizon
    log-reward ``|a - b| / max(|a|, GAP_FLOOR)`` over the ``draws`` compared where both are
    finite, the ``disagreements`` (draws where one of the two is finite and the other not), and
    whether the model is declared ``approximate``."""

    model: str
    gap: float
    draws: int
    disagreements: int
    approximate: bool

    def describe(self) -> str:
        """E.g. ``symbolic() (declared approximate): max relative gap 0.031 to the kernel over 32
        draws``."""
        how = " (declared approximate)" if self.approximate else ""
        odd = (f", {self.disagreements} of them finite in one only" if self.disagreements
               else "")
        return (f"{self.model}(){how}: max relative gap {self.gap:.2g} to the kernel over "
                f"{self.draws} draws{odd}")


def _finite_gaps(kernel_values: np.ndarray, model_values: np.ndarray) -> tuple[float, int]:
    """The largest ``|a - b| / max(|a|, GAP_FLOOR)`` where both are finite (0 if none) and the
    draws where exactly one of the two is finite."""
    a, b = np.isfinite(kernel_values), np.isfinite(model_values)
    both = a & b
    gaps = (np.abs(kernel_values[both] - model_values[both])
            / np.maximum(np.abs(kernel_values[both]), GAP_FLOOR))
    return float(gaps.max(initial=0.0)), int(np.sum(a != b))


def _kernel_values(problem: HorizonProblem, x0: np.ndarray, v: np.ndarray,
                   u: np.ndarray) -> np.ndarray:
    """The kernel's log-reward of each draw ``(x0[d], v[d], u[d])``, one replicate a call (a
    kernel may assume the rows of one call share all but their navigation states)."""
    memo = problem.new_memo()
    return np.array([log_reward(problem, x0[d:d + 1], v[d:d + 1], u[d], memo)[0]
                     for d in range(x0.shape[0])])


def _symbolic_costs(model: SymbolicModel, x0, v, u) -> np.ndarray:
    """Minus the log-reward of each draw as the CasADi model gives it (NMPC's cost of the
    rollout), NaN where the rollout leaves the model's hard state bounds (NMPC never plans
    there, so the draw is not compared)."""
    low = np.asarray(model.state_low, dtype=np.float64)
    high = np.asarray(model.state_high, dtype=np.float64)
    costs = np.empty(x0.shape[0])
    for d in range(x0.shape[0]):
        x, cost, inside = x0[d], 0.0, True
        for t in range(u.shape[1]):
            x_next, path, running = model.interval(x, u[d, t], v[d, t])
            x = np.asarray(x_next).ravel()
            states = np.concatenate([x, np.asarray(path).ravel()]).reshape(-1, x.size)
            inside &= bool(np.all((states >= low) & (states <= high)))
            cost += float(model.node_cost(x)) + float(running)
        costs[d] = cost if inside else np.nan
    return costs


def _stagewise_costs(model: StagewiseModel, x0, u) -> np.ndarray:
    """``sum_i sum_j r_ij^2`` of each draw's stage rollout (iLQR's cost; ``v = 0``), inf where
    the rollout overflows (a start the model does not survive)."""
    costs = np.empty(x0.shape[0])
    with np.errstate(invalid="ignore", over="ignore"):
        for d in range(x0.shape[0]):
            z, cost = np.asarray(model.start(x0[d]), dtype=np.float64), 0.0
            for i in range(u.shape[1]):
                z_next, r = model.step(x0[d], z[None], u[d, i][None], i)
                z, cost = np.asarray(z_next)[0], cost + float(np.sum(np.square(r[0])))
            costs[d] = cost if np.isfinite(cost) else np.inf
    return costs


def check_optional_model(problem: HorizonProblem, method: str, x0: np.ndarray, u: np.ndarray,
                         rng: np.random.Generator, owner: str | None = None) -> ModelGap:
    """``problem.<method>()`` (``"symbolic"`` or ``"stagewise"``) measured against the kernel on
    the draws of states ``x0`` ``(D, nx)`` (e.g. the filter's prior) and controls ``u``
    ``(D, N, nu)`` inside the control box, with the disturbances the model's planner uses: the
    problem's (drawn from ``rng``) for the CasADi model, as NMPC's scenarios; ``v = 0`` for the
    stages, as iLQR.  Draws of a CasADi rollout outside its hard state bounds are not compared
    (NMPC never plans there); a stage rollout that overflows counts as a log-reward of -inf.
    Returns the :class:`ModelGap`.  A gap beyond :data:`ROUNDING_GAP` or a disagreement on
    finiteness of a model not declared ``approximate``, or no draw left to compare, is one
    ProblemContractError line naming ``owner`` (default the problem's class), the model and the
    gap."""
    owner = owner or f"problem {type(problem).__name__}"
    kind = MODEL_KINDS[method]
    if getattr(problem, method, None) is None:
        raise ProblemContractError(f"{owner}: the horizon problem {type(problem).__name__} has "
                                   f"no {method}() (a {kind})")
    model = getattr(problem, method)()
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    u = np.ascontiguousarray(u, dtype=np.float64)
    draws, n = x0.shape[0], problem.horizon
    if method == "symbolic":
        v = np.asarray(problem.sample_disturbances(draws, rng), dtype=np.float64)
        costs = _symbolic_costs(model, x0, v, u)
    else:
        v = np.zeros((draws, n, problem.nv))
        costs = _stagewise_costs(model, x0, u)
    values = _kernel_values(problem, x0, v, u)
    compared = ~np.isnan(costs)
    if not compared.any():
        raise ProblemContractError(
            f"{owner}: {method}() ({kind}) cannot be compared with the kernel: all {draws} random "
            "draws leave its state bounds")
    gap, disagreements = _finite_gaps(values[compared], -costs[compared])
    result = ModelGap(method, gap, int(compared.sum()), disagreements, bool(model.approximate))
    if (gap > ROUNDING_GAP or disagreements) and not result.approximate:
        odd = (f" and {disagreements} draws finite in one only" if disagreements else "")
        raise ProblemContractError(
            f"{owner}: {method}() ({kind}) differs from the kernel's log-reward by {gap:.2g} "
            f"relative{odd} (over {result.draws} random draws; rounding is <= "
            f"{ROUNDING_GAP:g}): fix it, or declare it {kind}(..., approximate=True) if it "
            "differs on purpose")
    return result
