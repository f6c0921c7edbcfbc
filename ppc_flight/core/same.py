"""The SAME planner: annealed Gibbs sampling of the control trajectory (paper Section 3.1).

The augmented target with rho replicates ``c(j) = (x_k(j), v(j))`` (15) is

    p~(u, c(1..rho) | h)  ∝  prod_j r(c(j), u) p(y_k | x_k(j)) p(x_k(j) | y_{0:k-1}) p(v(j)),

whose u-marginal is ``p~(u | h)^rho`` (16); letting rho grow (Algorithm 1) concentrates u on the
marginal MAP, the control trajectory maximising the expected horizon reward (13)-(14).  One
iteration ``l``:

1. new replicates (``rho(l) > rho(l-1)``) start from the filter ``{x~_k, W_k}`` and the prior (11);
2. Algorithm 2: for every replicate an independent proposal ``x_k ~ (12)``, ``v ~ (11)``, accepted
   with (17);
3. Algorithm 3: a random-walk proposal ``u' = u + step * N(0, I)``, rejected outright outside the
   control box, otherwise accepted with (18).

``control_box = "reflect"`` folds the proposal back into the box at its faces instead of rejecting
it (a reflected random walk: still symmetric, so (18) is unchanged); it matters where the optimum
lies on the box, where about half of the rejecting proposals are wasted per component at a face.

``sampler = "paper"`` with ``proposal = "all"`` and ``step_scaling = "constant"`` is exactly this.
``proposal = "block"`` perturbs a random contiguous run of the controls only; ``proposal =
"mixed"`` draws, in each iteration independently and with probability 1/2 each, either such a
block or the whole trajectory (a mixture of the two kernels: block moves re-plan a part of the
trajectory quickly, whole-trajectory moves keep its first controls from drifting along the flat
directions of the reward); ``step_scaling = "inv_sqrt_rho"`` shrinks the step as ``1/sqrt(rho)``
(the target's curvature grows with rho).  ``proposal_smoothing = W > 1`` draws the increments
along the horizon as a moving sum of ``W`` independent normals over ``sqrt(W)`` (each still
``N(0, 1)``, neighbours ``d`` intervals apart correlated ``(W - |d|) / W``): moves that bend the
control trajectory as a whole instead of roughening it, where the best trajectories are smooth.
All keep q symmetric (the choice of kernel does not depend on the state), so (18) is unchanged;
the reflected walk is symmetric only with independent components, so smoothing needs the
rejecting box.  ``sampler = "tempered"`` adds parallel tempering (the population MCMC the paper
suggests, Jasra et al. 2007) during the hold phase of the schedule (the first iterations at the
starting rho): ``chains`` copies of the chain at inverse temperatures
``beta`` from 1 down to ``min_beta`` (geometric; ``p~^(beta rho)``, i.e. a fractional rho), with an
exchange move between a random neighbouring pair every iteration.  After the hold phase the cold
chain (beta = 1) continues alone; ``temper_fraction`` > 0 extends the tempering phase to the first
``max(hold, temper_fraction * L)`` iterations (the chains stay at ``p~^(beta rho(l))`` while rho
grows), so that the cold chain keeps exchanging with hot chains while the annealing selects its
mode.  ``chain_init = "faces"`` starts
the chains other than the cold one alternately at the upper and lower faces of the control box
(over-dispersed starts: where a chain starts does not change what it samples, only how soon).
Acceptances are computed in the log domain (:mod:`ppc_flight.core.same_kernels`).

The planner is stateless: :meth:`SamePlanner.run` takes everything it needs and returns the final
:class:`ChainState` and separate :class:`SameDiagnostics`; :meth:`SamePlanner.plan` is the same run
as the harness's one planner protocol (:mod:`ppc_flight.core.planner`).

The log-reward's scale acts as an inverse temperature (the target of ``u`` is ``r^rho``, (16)):
:mod:`ppc_flight.core.model` says how to choose it.

**Against a deadline** (:class:`~ppc_flight.core.planner.Budget`) SAME is anytime: it runs the
schedule of its ``L`` iterations and then, while the deadline has not passed, goes on at the final
rho (the iterations averaged by the ``final_mean`` estimates), up to ``DEADLINE_HEADROOM`` times
``L`` in all; it reads the clock after each block of iterations, the blocks then about
``1 / DEADLINE_BLOCKS`` of the schedule's proposals each, and begins another block while it fits
(:func:`~ppc_flight.core.planner.fits`); a deadline that comes first ends the annealing
where it is.  The work is the iterations run, ``(l,)``: ``Budget(work=(l,))`` runs the
same blocks on the same draws and stops after the same one.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ppc_flight.util.validation import param, validate
from ppc_flight.core.model import HorizonProblem, StateSpaceModel
from ppc_flight.core.planner import DEADLINE_HEADROOM, Budget, Plan, Replicates, fits
from ppc_flight.core.resampling import multinomial
from ppc_flight.core.same_kernels import Chain, ControlWalk, Draws, Scratch, Trace
from ppc_flight.errors import ConfigError


@dataclass(frozen=True)
class SameConfig:
    """Settings of the SAME sampler that do not depend on the problem."""

    sampler: str = param("tempered", choices=("paper", "tempered"),
                         doc="'paper': Algorithms 1-3 as written; 'tempered': + parallel tempering")
    step_size: tuple[float, ...] = param((0.5,), lo=0.0, lo_open=True,
                                         doc="random-walk std of each control component (one value "
                                             "for all, or one per component)")
    proposal: str = param("block", choices=("all", "block", "mixed"),
                          doc="'all': perturb every control of the trajectory; 'block': a random "
                              "contiguous run of them; 'mixed': each iteration one or the other "
                              "with probability 1/2 (all symmetric)")
    proposal_smoothing: int = param(1, lo=1, hi=1000,
                                    doc="window W (control intervals) of the moving average along "
                                        "the horizon of the random-walk increments: 1 independent "
                                        "(the paper); W > 1 correlated (W - |d|) / W between "
                                        "intervals d apart, each still of sd step (needs "
                                        "control_box = 'reject')")
    step_scaling: str = param("inv_sqrt_rho", choices=("constant", "inv_sqrt_rho"),
                              doc="'inv_sqrt_rho': step / sqrt(beta rho(l)), matching the target's "
                                  "curvature, which grows with rho")
    max_step_factor: float = param(10.0, lo=1.0, doc="cap on the inv_sqrt_rho enlargement")
    chains: int = param(8, lo=2, doc="tempered sampler: number of chains")
    min_beta: float = param(0.02, lo=0.0, hi=1.0, lo_open=True, hi_open=True,
                            doc="tempered sampler: inverse temperature of the hottest chain")
    estimate: str = param("final_mean", choices=("last", "final_mean", "final_mean_faces"),
                          doc="the plan u*: 'last' = u^[L] (paper); 'final_mean' = the mean of the "
                              "cold chain over the iterations at the final rho (the concentrated "
                              "target's mean, a lower-variance estimate of its mode); "
                              "'final_mean_faces' = that mean with each control whose mode lies on "
                              "a face of the control box put on the face (mean_at_faces)")
    control_box: str = param("reject", choices=("reject", "reflect"),
                             doc="'reject': proposals outside the control box are rejected (paper "
                                 "Section 4); 'reflect': folded back in at its faces (symmetric)")
    temper_fraction: float = param(0.0, lo=0.0, hi=1.0,
                                   doc="tempered sampler: tempering lasts max(hold, fraction * L) "
                                       "iterations (0: the hold phase of the schedule only)")
    chain_init: str = param("copy", choices=("copy", "faces"),
                            doc="tempered sampler: 'copy': every chain starts at u_init; 'faces': "
                                "the cold chain does, the others alternately at the upper and "
                                "lower faces of the control box")
    figure2_statistic: str = param("previous", choices=("previous", "paper"),
                                   doc="the Figure-2 trace: proposals under u^[l-1] ('previous', "
                                       "free) or under u^[l] as the paper ('paper': one more "
                                       "evaluation of the proposals per accepted control move)")
    block_rows: int = param(40000, lo=100, doc="replicate proposals pre-drawn per block (memory)")
    target_acceptance: float = param(0.0, lo=0.0, hi=1.0, hi_open=True,
                                     doc="0: fixed random-walk steps (the paper); > 0: adaptive "
                                         "steps, one scale factor on step_size moved toward this "
                                         "control acceptance rate of the cold chain every "
                                         "adapt_every iterations (Robbins-Monro on its log, gain "
                                         "3/sqrt(j) at the j-th update; 1 at the start of every "
                                         "plan)")
    adapt_every: int = param(100, lo=1, doc="iterations between two updates of the adaptive "
                                            "step scale (target_acceptance > 0)")

    def __post_init__(self):
        validate(self)
        if self.proposal_smoothing > 1 and not self.allows_smoothing:
            raise ConfigError(f"proposal_smoothing = {self.proposal_smoothing} needs control_box = "
                              f"'reject' (got {self.control_box!r}: folding correlated increments "
                              f"at the faces is not a symmetric proposal)")

    @property
    def allows_smoothing(self) -> bool:
        """Whether ``proposal_smoothing`` > 1 keeps the walk symmetric: only where it rejects at
        the control box (folding correlated increments at the faces would not)."""
        return self.control_box == "reject"

    def step_for(self, nu: int) -> np.ndarray:
        """``step_size`` broadcast to ``(nu,)``."""
        s = np.asarray(self.step_size, dtype=np.float64)
        if s.size == 1:
            return np.full(nu, s[0])
        if s.size != nu:
            raise ConfigError(f"step_size = {self.step_size!r} must have 1 or {nu} entries")
        return s

    def betas(self) -> np.ndarray:
        """Inverse temperatures of the tempered chains, ``(chains,)``, cold first."""
        return np.geomspace(1.0, self.min_beta, self.chains)


def smoothed_normals(rng: np.random.Generator, shape: tuple, window: int) -> np.ndarray:
    """Standard normals of ``shape`` ``(..., N, nu)`` whose entries along axis -2 (the horizon)
    are moving sums of ``window`` independent standard normals divided by ``sqrt(window)``: each
    ``N(0, 1)``, entries ``d`` apart correlated ``max(0, window - |d|) / window``.  ``window = 1``
    draws exactly ``rng.standard_normal(shape)``.

    >>> e = smoothed_normals(np.random.default_rng(0), (20000, 3, 1), 2)[..., 0]
    >>> np.round(np.corrcoef(e.T), 1).tolist()
    [[1.0, 0.5, 0.0], [0.5, 1.0, 0.5], [0.0, 0.5, 1.0]]
    """
    if window == 1:
        return rng.standard_normal(shape)
    *lead, n, nu = shape
    white = rng.standard_normal((*lead, n + window - 1, nu))
    total = np.cumsum(white, axis=-2)
    total = np.concatenate([np.zeros_like(total[..., :1, :]), total], axis=-2)
    return (total[..., window:, :] - total[..., :-window, :]) / math.sqrt(window)


@dataclass(frozen=True)
class ChainState:
    """The SAME chain after the last iteration: ``u`` ``(N, nu)`` the plan u* (see
    ``SameConfig.estimate``); replicates ``x0`` ``(rho, nx)``,
    ``v`` ``(rho, N, nv)``; ``log_reward`` ``(rho,)`` = log r(c(j), u*); ``log_lik`` ``(rho,)`` =
    log p(y_k | x_k(j))."""

    u: np.ndarray
    x0: np.ndarray
    v: np.ndarray
    log_reward: np.ndarray
    log_lik: np.ndarray


@dataclass(frozen=True)
class SameDiagnostics:
    """Per-iteration diagnostics of the cold chain, each ``(L,)``.

    ``log_reward_proposed``: the paper's Figure 2 statistic ``rho(l)^-1 sum_j log r(c~(j), .)`` over
    the Algorithm-2 proposals, evaluated under ``u^[l]`` (the control after the iteration's
    Algorithm-3 move, as the paper's Figure 2) with ``figure2_statistic = "paper"``, else under
    ``u^[l-1]``; -inf where a proposal violates a state constraint handled by rejection;
    ``log_reward_chain``: ``rho(l)^-1 sum_j log r(c^[l](j), u^[l])`` of the chain itself;
    ``rho``; ``accepted_control`` (Algorithm 3); ``accepted_state`` (fraction of replicates,
    Algorithm 2); ``accepted_swap`` (tempering exchanges; False where not used).
    ``step_scale``: the adaptive step scale at the end (1 with fixed steps,
    ``SameConfig.target_acceptance``).
    """

    rho: np.ndarray
    log_reward_proposed: np.ndarray
    log_reward_chain: np.ndarray
    accepted_control: np.ndarray
    accepted_state: np.ndarray
    accepted_swap: np.ndarray
    tempered_iterations: int
    step_scale: float = 1.0

    @property
    def acceptance_control(self) -> float:
        return float(np.mean(self.accepted_control))

    @property
    def acceptance_state(self) -> float:
        return float(np.mean(self.accepted_state))


class Evaluator(Protocol):
    """Runs blocks of SAME iterations of its problem (with its own memo); see
    :mod:`ppc_flight.core.evaluators` and :func:`~ppc_flight.core.same_kernels.run_block`."""

    #: how many guesses of the coming controls the evaluator takes (``Scratch.guesses``; 0: none)
    anticipation_depth: int
    #: whether it runs :func:`~ppc_flight.core.same_kernels.run_block_batched` (``Scratch.batch``)
    batches_iterations: bool

    def run_block(self, walk: ControlWalk, chain: Chain, draws: Draws, trace: Trace,
                  scratch: Scratch) -> None: ...

    def evaluate(self, x0: np.ndarray, v: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
        """``out[b] = log r((x0[b], v[b]), u)``."""


#: ``(face - mean) / sd`` of a half-normal distribution, ``sqrt(2/pi) / sqrt(1 - 2/pi)``: the
#: distribution of a control whose target is a normal truncated at a face of the box with its mode
#: on that face.  A mode inside the box gives a larger ratio, one beyond the face (truncated
#: further) a smaller one, down to 1 (exponential).
HALF_NORMAL_FACE_RATIO = float(np.sqrt(2.0 / np.pi) / np.sqrt(1.0 - 2.0 / np.pi))


def mean_at_faces(mean: np.ndarray, mean_square: np.ndarray, u_low: np.ndarray,
                  u_high: np.ndarray) -> np.ndarray:
    """The chain's mean ``(N, nu)`` with each control whose mode lies on a face of the control box
    set onto that face (``estimate = "final_mean_faces"``).

    Near a face, the final-rho marginal of a control is its target truncated by the box, and its
    mean lies inside by about one standard deviation even where the mode (what SAME's annealing
    aims at, (16)) is the face itself, as for the saturated controls of the car.  Per component,
    with the chain's ``mean`` and ``mean_square`` (of ``u`` and ``u**2``, the same iterations): a
    normal truncated at the face and fitted to these two moments has its mode on (or beyond) the
    face exactly when ``face - mean <= HALF_NORMAL_FACE_RATIO * sd``; such a component is set to
    the face.  A component that passes this test at both faces (a marginal spread over the whole
    box) keeps its mean.
    """
    sd = np.sqrt(np.maximum(mean_square - mean * mean, 0.0))
    bound = HALF_NORMAL_FACE_RATIO * sd
    at_high = (u_high - mean) <= bound
    at_low = (mean - u_low) <= bound
    return np.where(at_high & ~at_low, u_high, np.where(at_low & ~at_high, u_low, mean))


#: the adaptive step scale's Robbins-Monro gain: ``log scale += ADAPT_GAIN (acceptance - target) /
#: sqrt(j)`` at the j-th update (``SameConfig.target_acceptance``); measured on the linear problem,
#: 1 leaves a step 100x too small at 0.45 acceptance against a 0.3 target after 40 updates, 2-5
#: reach 0.29-0.31 from 100x too small and too large
ADAPT_GAIN = 3.0

#: iterations of the compile-only run of :meth:`SamePlanner.warm_up`
WARM_UP_ITERATIONS = 2
#: against a deadline: the schedule's proposals per chain over this is the size of a block, after
#: each of which the clock is read
DEADLINE_BLOCKS = 32


class SamePlanner:
    """Plans a control trajectory for one horizon with SAME (Algorithm 1); a
    :class:`~ppc_flight.core.planner.Planner`.

    ``problem`` is a :class:`HorizonProblem`, ``model`` the :class:`StateSpaceModel` (for the
    observation likelihood), ``evaluator`` runs the iterations (in-process or pool), ``rho``
    ``(L,)`` the annealing schedule of every run (``schedule.rho_sequence(L)``, any non-decreasing
    positive integer array).
    """

    def __init__(self, problem: HorizonProblem, model: StateSpaceModel, config: SameConfig,
                 evaluator: Evaluator, rho: np.ndarray):
        self.problem = problem
        self.model = model
        self.config = config
        self.evaluator = evaluator
        self.rho = np.asarray(rho, dtype=np.int64)
        if self.rho.ndim != 1 or self.rho.size == 0 or np.any(self.rho < 1) \
                or np.any(np.diff(self.rho) < 0):
            raise ValueError("rho must be a non-empty, non-decreasing (L,) array of integers >= 1")
        self._walk = ControlWalk(config.step_for(problem.nu),
                                 np.asarray(problem.u_low, dtype=np.float64),
                                 np.asarray(problem.u_high, dtype=np.float64),
                                 config.control_box == "reflect",
                                 config.figure2_statistic == "paper")

    #: plans against a deadline (module docstring)
    anytime = True

    def plan(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
             rng: np.random.Generator, budget: Budget | None = None) -> Plan:
        """:meth:`run` as a :class:`~ppc_flight.core.planner.Plan`: the plan u*, the
        :class:`SameDiagnostics`, the replicate evaluations of Algorithms 2 and 3 (``2 rho(l)``
        per chain and iteration, a proposal outside the control box included) and the work
        ``(iterations,)``."""
        state, diag = self.run(u_init, replicates, y, rng, budget)
        chains = np.where(np.arange(diag.rho.size) < diag.tempered_iterations,
                          self.config.chains, 1)
        return Plan(state.u, diag, int(2 * np.sum(chains * diag.rho)), (int(diag.rho.size),))

    def warm_up(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
                rng: np.random.Generator) -> None:
        """A run of the first :data:`WARM_UP_ITERATIONS` iterations of the schedule: compiles the
        block runner and the problem's kernels (once per process)."""
        self.with_rho(self.rho[:WARM_UP_ITERATIONS]).run(u_init, replicates, y, rng)

    def with_rho(self, rho: np.ndarray) -> "SamePlanner":
        """The same planner with the annealing schedule ``rho`` ``(L,)``."""
        return SamePlanner(self.problem, self.model, self.config, self.evaluator, rho)

    def run(self, u_init: np.ndarray, replicates: Replicates, y: np.ndarray,
            rng: np.random.Generator, budget: Budget | None = None
            ) -> tuple[ChainState, SameDiagnostics]:
        """Run the ``L`` SAME iterations of the schedule from ``u_init`` ``(N, nu)`` (with a
        ``budget``: until its deadline, or its work; module docstring).

        ``y`` is the current observation ``y_k``; ``replicates.proposal`` samples (12) (the
        proposal of Algorithm 2); ``replicates.start`` is the filter ``{x~_k, W_k}`` that new
        replicates start from.
        """
        p, cfg, rho = self.problem, self.config, self.rho
        posterior, predictive = replicates.start, replicates.proposal
        u_init = np.asarray(u_init, dtype=np.float64)
        if u_init.shape != (p.horizon, p.nu):
            raise ValueError(f"u_init has shape {u_init.shape}, expected {(p.horizon, p.nu)}")
        walk = self._walk
        if np.any(u_init < walk.u_low) or np.any(u_init > walk.u_high):
            raise ValueError("u_init lies outside the control box")
        n_iter = rho.size
        hold = int(np.argmax(rho != rho[0])) if np.any(rho != rho[0]) else n_iter
        hold = max(hold, min(int(round(cfg.temper_fraction * n_iter)), n_iter))
        block_limit = None
        if budget is not None:      # anytime: the schedule, then its final rho; small blocks
            block_limit = max(int(rho.max()), -(-int(rho.sum()) // DEADLINE_BLOCKS))
            rho = np.concatenate([rho, np.full((DEADLINE_HEADROOM - 1) * n_iter, rho[-1])])
            n_iter = rho.size
        tempered = cfg.sampler == "tempered" and hold > 0
        betas = cfg.betas() if tempered else np.ones(1)
        n_chains = betas.size
        capacity = int(rho.max())

        u = np.repeat(u_init[None], n_chains, axis=0)
        if cfg.chain_init == "faces":
            u[1::2], u[2::2] = walk.u_high, walk.u_low
        chain = Chain(u=u, x0=np.zeros((n_chains, capacity, p.nx)),
                      v=np.zeros((n_chains, capacity, p.horizon, p.nv)),
                      lr=np.zeros((n_chains, capacity)), ll=np.zeros((n_chains, capacity)),
                      rho_cur=np.zeros(n_chains, dtype=np.int64), betas=betas,
                      u_sum=np.zeros((p.horizon, p.nu)), u_sq_sum=np.zeros((p.horizon, p.nu)))
        init_x = posterior.particles[multinomial(posterior.weights, rng, n_chains * capacity)]
        init_x = np.ascontiguousarray(init_x.reshape(n_chains, capacity, p.nx))
        init_v = p.sample_disturbances(n_chains * capacity, rng).reshape(chain.v.shape)
        init_ll = self.model.log_likelihood(y, init_x.reshape(-1, p.nx)).reshape(chain.lr.shape)
        trace = Trace.zeros(n_iter)
        batched = getattr(self.evaluator, "batches_iterations", False)
        scratch = Scratch.allocate(capacity, p.horizon, p.nx, p.nu, p.nv,
                                   guesses=getattr(self.evaluator, "anticipation_depth", 0),
                                   batch_chains=n_chains if batched else 0)
        average = (rho == rho[-1]) if cfg.estimate != "last" else np.zeros(n_iter, np.bool_)

        adaptive = cfg.target_acceptance > 0.0
        scale, updates = 1.0, 0
        start, blocks, began = 0, 0, time.perf_counter()
        for stop in self._block_ends(rho, hold if tempered else n_iter, n_chains,
                                     cfg.adapt_every if adaptive else n_iter, block_limit):
            if budget is not None and start > 0 and (
                    start >= budget.work[0] if budget.work is not None
                    else not fits(budget.deadline, began, blocks, time.perf_counter())):
                break
            blocks += 1
            if tempered and start == hold:  # leave the tempering phase: the cold chain goes on
                chain = chain.cold()
                init_x, init_v, init_ll = init_x[:1].copy(), init_v[:1].copy(), init_ll[:1].copy()
                n_chains = 1
            r = rho[start:stop]
            offsets = np.concatenate([[0], np.cumsum(r)[:-1]]).astype(np.int64)
            s = int(r.sum())
            prop_x = np.ascontiguousarray(predictive.sample(n_chains * s, rng).reshape(n_chains, s, p.nx))
            prop_v = p.sample_disturbances(n_chains * s, rng).reshape(n_chains, s, p.horizon, p.nv)
            prop_ll = self.model.log_likelihood(y, prop_x.reshape(-1, p.nx)).reshape(n_chains, s)
            log_u_state = np.log(rng.random((n_chains, s)))
            eps = self._control_steps(rng, chain.betas, r)
            log_u_control = np.log(rng.random((n_chains, stop - start)))
            swap_pair = rng.integers(0, max(n_chains - 1, 1), stop - start)
            log_u_swap = np.log(rng.random(stop - start))
            sl = slice(start, stop)
            draws = Draws(r, offsets, average[sl], init_x, init_v, init_ll, prop_x, prop_v,
                          prop_ll, log_u_state, eps, log_u_control, swap_pair, log_u_swap)
            block_walk = walk._replace(step=walk.step * scale) if adaptive else walk
            self.evaluator.run_block(block_walk, chain, draws, Trace(*(a[sl] for a in trace)),
                                     scratch)
            if adaptive:     # Robbins-Monro on log(scale), diminishing gain
                updates += 1
                rate = float(np.mean(trace.accepted_control[sl]))
                scale *= math.exp(ADAPT_GAIN * (rate - cfg.target_acceptance) / math.sqrt(updates))
            start = stop

        done = start                               # the iterations run
        rho, average, trace = rho[:done], average[:done], Trace(*(a[:done] for a in trace))
        n = int(chain.rho_cur[0])
        u_star, lr_star = chain.u[0].copy(), chain.lr[0, :n].copy()
        x0_star, v_star = chain.x0[0, :n].copy(), chain.v[0, :n].copy()
        n_averaged = int(average.sum())
        if n_averaged:
            u_star = chain.u_sum / n_averaged
            if cfg.estimate == "final_mean_faces":
                u_star = mean_at_faces(u_star, chain.u_sq_sum / n_averaged, walk.u_low, walk.u_high)
            self.evaluator.evaluate(x0_star, v_star, u_star, lr_star)
        state = ChainState(u_star, x0_star, v_star, lr_star, chain.ll[0, :n].copy())
        diag = SameDiagnostics(rho, trace.proposed, trace.chain, trace.accepted_control,
                               trace.accepted_state, trace.accepted_swap, hold if tempered else 0,
                               scale)
        return state, diag

    def _control_steps(self, rng: np.random.Generator, betas: np.ndarray, rho: np.ndarray) -> np.ndarray:
        """Standard-normal increments ``(K, L, N, nu)`` of Algorithm 3 (moving sums along the
        horizon with ``proposal_smoothing`` > 1), masked to a random block (``proposal =
        "block"``; ``"mixed"``: unmasked in a random half of the iterations) and scaled by
        ``1 / sqrt(beta rho)`` (``"inv_sqrt_rho"``); ``propose_control`` multiplies them by
        ``step``."""
        cfg, n = self.config, self.problem.horizon
        eps = smoothed_normals(rng, (betas.size, rho.size, n, self.problem.nu),
                               cfg.proposal_smoothing)
        if cfg.proposal in ("block", "mixed"):
            first = rng.integers(0, n, (betas.size, rho.size, 1))
            length = rng.integers(1, n + 1, (betas.size, rho.size, 1))
            t = np.arange(n)
            mask = (t >= first) & (t < first + length)
            if cfg.proposal == "mixed":
                mask |= rng.random((betas.size, rho.size, 1)) < 0.5
            eps *= mask[..., None]
        if cfg.step_scaling == "inv_sqrt_rho":
            factor = np.minimum(1.0 / np.sqrt(betas[:, None] * rho[None, :]), cfg.max_step_factor)
            eps *= factor[:, :, None, None]
        return eps

    def _block_ends(self, rho: np.ndarray, phase_end: int, n_chains: int, every: int,
                    limit: int | None = None):
        """Block boundaries: at most ``block_rows`` proposals per block (and at most ``limit``
        per chain where given), a boundary at the end of the tempering phase and at every
        multiple of ``every`` iterations."""
        limit = max(min(self.config.block_rows // n_chains, limit or self.config.block_rows),
                    int(rho.max()))
        cum = np.cumsum(rho)
        start, base = 0, 0
        while start < rho.size:
            stop = int(np.searchsorted(cum, base + limit, side="right"))
            stop = max(stop, start + 1)
            if start < phase_end < stop:
                stop = phase_end
            stop = min(stop, rho.size, (start // every + 1) * every)
            yield stop
            base = cum[stop - 1]
            start = stop
