"""Compiled inner steps of the SAME planner (paper Algorithms 1-3), all in the log domain.

The planner (:mod:`ppc_flight.core.same`) draws every random number of a block of iterations in
advance and hands the block to :func:`run_block` as four typed structures (numba-compatible
``NamedTuple`` classes of arrays, blackjax's state/info split): the :class:`Chain` carried from
block to block, the block's :class:`Draws`, its per-iteration :class:`Trace` and
:class:`Scratch` space; the proposal settings are a :class:`ControlWalk`, fixed at the
planner's construction.
``run_block`` is one source with two executions:

* compiled with numba, taking the problem's njit log-reward kernel as a first-class function
  (the in-process evaluator: one compiled call per block);
* interpreted (``run_block.py_func``), taking any Python callable with the kernel's signature (the
  process-pool evaluator) and the same structures, while the per-replicate loops stay in the
  compiled helpers below.

Both consume the same pre-drawn numbers and sum replicate log-rewards in the same order, so they
give bit-identical chains.  :func:`run_block_batched` is the compiled variant for a problem with a
``kernel_each`` (one control trajectory per replicate): it gathers every chain's evaluations of an
iteration into one call, and takes every decision on the same numbers, so its chains are
bit-identical too.  ``run_block`` itself is compiled without numba's disk cache:
a first-class function argument makes its cache key depend on the kernel's address in the
process.  The evaluators run it inlined into a module generated for the problem's kernels, which
numba does cache (:mod:`ppc_flight.core.specialised`); called directly, it is compiled once per
process.
Chains are batched over a leading axis K (K > 1: parallel tempering, chain 0 is the cold chain
whose diagnostics are recorded).

Why one module of this length: it is one compiled unit -- the block runners and the Algorithm 2/3
steps they inline share the typed structures and their field layout, and the tests of bit-identity
between the runners (and the pool's interpreted one) are about this module as a whole.

Acceptance ratios (``beta`` is the chain's inverse temperature; 1 for the paper's sampler):

    (17)  log a = beta (log r(c', u) - log r(c, u)) + log p(y|x') - log p(y|x)
    (18)  log a = beta (sum_j log r(c_j, u') - sum_j log r(c_j, u))      (symmetric q)
    swap  log a = (beta_i - beta_{i+1}) (S_{i+1} - S_i),   S = sum_j log r(c_j, u)

A NaN ratio arises only when both states are impossible (``-inf - -inf``, e.g. both violate a
state constraint handled by rejection); the move is then accepted so that the chain can leave the
impossible region.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ppc_flight.util.jit import kernel


class ControlWalk(NamedTuple):
    """The random-walk proposal of Algorithm 3 (:func:`propose_control`): ``step``, ``u_low``,
    ``u_high`` ``(nu,)``; ``reflect`` folds proposals back into the box instead of rejecting them;
    ``statistic_after_move`` records the Figure-2 statistic under the control after the move
    (the paper's, one more evaluation of the proposals when a move is accepted) rather than
    under the control before it (free)."""

    step: np.ndarray
    u_low: np.ndarray
    u_high: np.ndarray
    reflect: bool
    statistic_after_move: bool


class Chain(NamedTuple):
    """The state of K chains, carried from block to block (mutated in place by :func:`run_block`).

    ``u`` ``(K, N, nu)``; replicates ``x0`` ``(K, R, nx)``, ``v`` ``(K, R, N, nv)`` (R: capacity,
    rho_max); ``lr`` / ``ll`` ``(K, R)`` their log-rewards under the chain's ``u`` / their
    log-likelihoods; ``rho_cur`` ``(K,)`` int64 replicates in use; ``betas`` ``(K,)`` inverse
    temperatures (1 for the cold chain); ``u_sum`` / ``u_sq_sum`` ``(N, nu)`` the sums of the cold
    chain's ``u`` and of its square over the iterations flagged in :attr:`Draws.average` so far.
    """

    u: np.ndarray
    x0: np.ndarray
    v: np.ndarray
    lr: np.ndarray
    ll: np.ndarray
    rho_cur: np.ndarray
    betas: np.ndarray
    u_sum: np.ndarray
    u_sq_sum: np.ndarray

    def cold(self) -> Chain:
        """A copy of the cold chain alone (K = 1, beta = 1), sharing ``u_sum`` and ``u_sq_sum``."""
        return Chain(*(a[:1].copy() for a in (self.u, self.x0, self.v, self.lr, self.ll,
                                               self.rho_cur)), betas=np.ones(1), u_sum=self.u_sum,
                     u_sq_sum=self.u_sq_sum)


class Draws(NamedTuple):
    """The schedule of a block of L iterations and every random number it consumes.

    Schedule: ``rho`` ``(L,)`` int64 replicates of each iteration; ``offsets`` ``(L,)`` int64
    where iteration ``l``'s proposals start (``cumsum`` of ``rho``); ``average`` ``(L,)`` bool,
    iterations whose cold-chain ``u`` is added to :attr:`Chain.u_sum` (and its square to
    :attr:`Chain.u_sq_sum`).
    New replicates (Algorithm 2 line 1), indexed by slot: ``init_x`` ``(K, R, nx)``, ``init_v``
    ``(K, R, N, nv)``, ``init_ll`` ``(K, R)``.  Independent state proposals, iteration ``l`` at
    ``offsets[l]:offsets[l] + rho[l]`` (S = sum of ``rho``): ``prop_x`` ``(K, S, nx)``, ``prop_v``
    ``(K, S, N, nv)``, ``prop_ll`` ``(K, S)``, ``log_u_state`` ``(K, S)``.  Control proposals:
    ``eps`` ``(K, L, N, nu)`` increments, ``log_u_control`` ``(K, L)``.  Exchanges:
    ``swap_pair`` ``(L,)`` int64 the lower chain of the pair, ``log_u_swap`` ``(L,)``.
    ``log_u_*`` are logs of uniforms.
    """

    rho: np.ndarray
    offsets: np.ndarray
    average: np.ndarray
    init_x: np.ndarray
    init_v: np.ndarray
    init_ll: np.ndarray
    prop_x: np.ndarray
    prop_v: np.ndarray
    prop_ll: np.ndarray
    log_u_state: np.ndarray
    eps: np.ndarray
    log_u_control: np.ndarray
    swap_pair: np.ndarray
    log_u_swap: np.ndarray


class Trace(NamedTuple):
    """Per-iteration outputs of the cold chain, each ``(L,)`` (see ``SameDiagnostics``): the
    Figure-2 statistic ``mean_j log r(c~(j), u)`` of the proposals (``proposed``; ``u`` is
    ``u^[l]``, the paper's, or ``u^[l-1]``: :attr:`ControlWalk.statistic_after_move`), the
    chain's ``mean_j log r(c^[l](j), u^[l])`` (``chain``), control acceptance (bool), fraction of
    replicates accepted, swap acceptance (bool)."""

    proposed: np.ndarray
    chain: np.ndarray
    accepted_control: np.ndarray
    accepted_state: np.ndarray
    accepted_swap: np.ndarray

    @classmethod
    def zeros(cls, n_iter: int) -> Trace:
        """A trace of ``n_iter`` iterations, all zero / False."""
        return cls(np.zeros(n_iter), np.zeros(n_iter), np.zeros(n_iter, dtype=np.bool_),
                   np.zeros(n_iter), np.zeros(n_iter, dtype=np.bool_))


class IterationBatch(NamedTuple):
    """Work space of :func:`run_block_batched`, for K chains of R replicates (M = 2 max(K, 2) R
    rows: a single chain's call also holds the next iteration's rows).

    The rows of one ``evaluate_each`` call: ``x0`` ``(M, nx)``, ``v`` ``(M, N, nv)``, ``which``
    ``(M,)`` int64 (the row of ``controls`` each is evaluated under) and ``out`` ``(M,)``;
    ``controls`` ``(max(2K, 3), N, nu)``: rows ``0..K-1`` the chains' ``u``, rows ``K..2K-1``
    their control proposals ``u'``, row 2 of a single chain the next iteration's proposal;
    ``inside`` ``(K,)`` bool, whether ``u'`` is admissible; ``replaced`` ``(K, R)`` bool, the
    replicates Algorithm 2 replaced; ``lq`` ``(K, R)`` the replicates' log-rewards under ``u'``;
    ``fix_chain``, ``fix_replicate`` ``(M,)`` int64, the chain and replicate of each row of the
    second call; ``ahead`` ``(2, R)`` a single chain's next-iteration log-rewards (its
    Algorithm-2 proposals under ``u``, its replicates under the next ``u'``).  All sizes 0: not
    batched.
    """

    x0: np.ndarray
    v: np.ndarray
    which: np.ndarray
    out: np.ndarray
    controls: np.ndarray
    inside: np.ndarray
    replaced: np.ndarray
    lq: np.ndarray
    fix_chain: np.ndarray
    fix_replicate: np.ndarray
    ahead: np.ndarray

    @classmethod
    def allocate(cls, chains: int, capacity: int, horizon: int, nx: int, nu: int,
                 nv: int) -> IterationBatch:
        """Buffers for ``chains`` chains of up to ``capacity`` replicates (0 chains: none)."""
        m = 2 * max(chains, 2) * capacity if chains else 0
        n_controls = max(2 * chains, 3) if chains else 0
        return cls(np.empty((m, nx)), np.empty((m, horizon, nv)), np.empty(m, dtype=np.int64),
                   np.empty(m), np.empty((n_controls, horizon, nu)),
                   np.zeros(chains, dtype=np.bool_), np.zeros((chains, capacity), dtype=np.bool_),
                   np.empty((chains, capacity)), np.empty(m, dtype=np.int64),
                   np.empty(m, dtype=np.int64), np.empty((2, capacity if chains else 0)))


class Scratch(NamedTuple):
    """Work space of :func:`run_block`: ``lr`` ``(R,)`` log-rewards of proposals, ``u``
    ``(N, nu)`` the proposed control trajectory, ``guesses`` ``(G, N, nu)`` the controls handed
    to the problem's anticipation kernel (G = 0: none), ``replaced`` ``(R,)`` bool where
    :func:`state_step` writes the replicates an Algorithm-2 move replaced (``run_block`` does not
    read it; :func:`run_block_batched` uses ``batch.replaced``), ``batch`` the
    :class:`IterationBatch` of :func:`run_block_batched` (empty for :func:`run_block`);
    ``moves_tried``, ``moves_accepted`` ``(N,)`` int64: the cold chain's control moves evaluated
    so far and those accepted, by the first interval the move changes (the acceptance
    estimate :func:`_guess_next` follows; it decides only which controls are anticipated)."""

    lr: np.ndarray
    u: np.ndarray
    guesses: np.ndarray
    replaced: np.ndarray
    batch: IterationBatch
    moves_tried: np.ndarray
    moves_accepted: np.ndarray

    @classmethod
    def allocate(cls, capacity: int, horizon: int, nx: int, nu: int, nv: int, guesses: int = 0,
                 batch_chains: int = 0) -> Scratch:
        """Work space for up to ``capacity`` replicates, ``guesses`` anticipated controls and,
        for :func:`run_block_batched`, ``batch_chains`` chains (0: :func:`run_block`)."""
        return cls(np.empty(capacity), np.empty((horizon, nu)), np.empty((guesses, horizon, nu)),
                   np.zeros(capacity, dtype=np.bool_),
                   IterationBatch.allocate(batch_chains, capacity, horizon, nx, nu, nv),
                   np.zeros(horizon, dtype=np.int64), np.zeros(horizon, dtype=np.int64))


class AcceptanceBound(NamedTuple):
    """What decides the control move about to be evaluated (18): it is accepted iff
    ``_accept(log_u, beta * (S' - lr_sum))``, ``S'`` the ordered sum of the proposal's replicate
    log-rewards and ``lr_sum`` the current ones'.  Handed to the anticipation kernel, so that a
    problem whose log-rewards only fall as a rollout goes on can stop one that is already
    rejected (:func:`rejected_by`)."""

    beta: float
    log_u: float
    lr_sum: float


@kernel
def _accept(log_u, log_a):
    return log_u < log_a or np.isnan(log_a)


@kernel
def rejected_by(bound, upper):
    """Whether the control move is rejected whatever the rest of its evaluation adds, given
    ``upper`` ``(rho,)``, upper bounds of the proposal's replicate log-rewards (their partial sums
    of non-positive terms, in the kernel's order: floating-point addition is monotone, so the
    final sums can only be smaller and the acceptance ratio only lower).  Never where the
    current log-rewards are not finite (an impossible state is always left).  The one move
    decided otherwise than by the whole evaluation: one whose rollout would turn NaN after its
    partial cost already rejects it (the NaN rule of ``_accept`` would accept it)."""
    if not np.isfinite(bound.lr_sum):
        return False
    return not _accept(bound.log_u, bound.beta * (_ordered_sum(upper) - bound.lr_sum))


@kernel
def _ordered_sum(a):
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i]
    return s


@kernel
def state_step(beta, lp, px, pv, pll, log_u, x0, v, lr, ll, replaced):
    """Algorithm 2 for ``rho`` replicates in place: proposal ``(px, pv)`` with log-reward ``lp`` and
    log-likelihood ``pll`` replaces ``(x0, v, lr, ll)`` row-wise where (17) accepts, and
    ``replaced[j]`` says whether row ``j`` was replaced.  Returns the number accepted.  Shapes:
    ``lp, pll, log_u, lr, ll, replaced`` ``(rho,)``, ``px, x0`` ``(rho, nx)``, ``pv, v``
    ``(rho, N, nv)``."""
    n = 0
    for j in range(lp.shape[0]):
        log_a = beta * (lp[j] - lr[j]) + (pll[j] - ll[j])
        replaced[j] = _accept(log_u[j], log_a)
        if replaced[j]:
            x0[j] = px[j]
            v[j] = pv[j]
            lr[j] = lp[j]
            ll[j] = pll[j]
            n += 1
    return n


@kernel
def propose_control(u, eps, walk, out):
    """Random-walk proposal ``out = u + step * eps`` (``u, eps, out`` ``(N, nu)``; ``step``,
    ``u_low``, ``u_high`` ``(nu,)`` and ``reflect`` from the :class:`ControlWalk` ``walk``).
    ``reflect`` False: returns False if it leaves the control box (rejected, paper Section 4).
    ``reflect`` True: every component is folded back into ``[u_low, u_high]`` at the faces (mirror
    images, period ``2 (u_high - u_low)``) and True is returned; with independent, per-component
    symmetric increments the folded kernel is still symmetric, q(u'|u) = q(u|u'), so (18) is
    unchanged."""
    step, u_low, u_high, reflect = walk.step, walk.u_low, walk.u_high, walk.reflect
    inside = True
    for t in range(u.shape[0]):
        for i in range(u.shape[1]):
            y = u[t, i] + step[i] * eps[t, i]
            if reflect:
                width = u_high[i] - u_low[i]
                s = (y - u_low[i]) % (2.0 * width)
                y = u_low[i] + (2.0 * width - s if s > width else s)
            elif y < u_low[i] or y > u_high[i]:
                inside = False
            out[t, i] = y
    return inside


@kernel
def control_log_ratio(beta, lq, lr):
    """(18) with a symmetric proposal: ``beta * (sum lq - sum lr)`` over the rho replicates."""
    return beta * (_ordered_sum(lq) - _ordered_sum(lr))


@kernel
def swap_step(chain, i, log_u, rho):
    """Parallel-tempering exchange of the whole states of chains ``i`` and ``i + 1``."""
    s_i = _ordered_sum(chain.lr[i, :rho])
    s_j = _ordered_sum(chain.lr[i + 1, :rho])
    if not _accept(log_u, (chain.betas[i] - chain.betas[i + 1]) * (s_j - s_i)):
        return False
    _swap_rows(chain.u, i)
    _swap_rows(chain.x0, i)
    _swap_rows(chain.v, i)
    _swap_rows(chain.lr, i)
    _swap_rows(chain.ll, i)
    return True


@kernel
def _swap_rows(a, i):
    tmp = a[i].copy()
    a[i] = a[i + 1]
    a[i + 1] = tmp


@kernel(inline="always")
def _accumulate_moments(u, u_sum, u_sq_sum):
    """Adds the control trajectory ``u`` ``(N, nu)`` to ``u_sum`` and its square to ``u_sq_sum``
    (:class:`Chain`), element by element (no temporary array)."""
    for t in range(u.shape[0]):
        for i in range(u.shape[1]):
            u_sum[t, i] += u[t, i]
            u_sq_sum[t, i] += u[t, i] * u[t, i]


@kernel
def _first_moved(eps):
    """The first interval a control increment ``eps`` ``(N, nu)`` changes (N: none)."""
    for t in range(eps.shape[0]):
        for i in range(eps.shape[1]):
            if eps[t, i] != 0.0:
                return t
    return eps.shape[0]


@kernel
def _likely_accepted(eps, tried, accepted):
    """Whether a control move with increment ``eps`` ``(N, nu)`` is more likely accepted than
    not, by the acceptance so far of the moves that start at the same interval (``tried``,
    ``accepted`` ``(N,)``, :class:`Scratch`; no move of that kind yet: rejected)."""
    first = _first_moved(eps)
    if first >= tried.shape[0]:
        return False
    return 2 * accepted[first] > tried[first]


@kernel
def _guess_next(u, eps, l, walk, tried, accepted, guesses):
    """The controls a single chain at ``u`` most likely evaluates from iteration ``l`` on, into
    ``guesses`` ``(G, N, nu)``; returns how many.  ``guesses[0]`` is iteration ``l``'s proposal
    ``u + step * eps[l]``; each next one is the proposal of the following iteration
    (``eps`` ``(L, N, nu)``, within the block) from the control the chain most likely holds then:
    the previous guess where :func:`_likely_accepted` expects that move to be accepted, else the
    control before it.  Proposals outside the control box are never evaluated and rejected
    (skipped).  Measured on the bench's later horizon (seeds 0-2): a block move's acceptance
    ranges from 0.03 (first interval 0) to 0.99 (interval 15) with 0.47 overall, so following the
    likely outcome guesses the next iteration's control right in 83 % of the iterations, against
    53 % for assuming every move rejected."""
    n = 0
    base = u
    for k in range(guesses.shape[0]):
        if l + k >= eps.shape[0]:
            break
        if propose_control(base, eps[l + k], walk, guesses[n]):
            if _likely_accepted(eps[l + k], tried, accepted):
                base = guesses[n]
            n += 1
    return n


@kernel(cache=False, nogil=True, inline="always")
def run_block(evaluate, anticipate, params, memo, walk, chain, draws, trace, scratch):
    """Run SAME iterations ``l = 0..L-1`` of one block (Algorithm 1, lines 3-6) in place.

    ``chain`` (:class:`Chain`) is mutated; ``draws`` (:class:`Draws`) are the block's schedule and
    randomness; the cold chain's diagnostics go to ``trace`` (:class:`Trace`, length L);
    ``walk`` is the :class:`ControlWalk`; ``scratch`` a :class:`Scratch`.  ``evaluate(x0, v, u,
    params, memo, out)`` is the log-reward kernel (:mod:`ppc_flight.core.model`);
    ``anticipate(x0, v, u, guesses, n_guesses, bound, params, memo)`` the problem's anticipation
    kernel (:class:`~ppc_flight.core.model.Anticipation`), told before each control evaluation of
    a single chain what comes next and what decides that evaluation's move (an
    :class:`AcceptanceBound`; with ``scratch.guesses`` of size 0 it is never called).
    Released from the GIL, so that helper threads run beside it.
    """
    u, x0, v, lr, ll, rho_cur = chain.u, chain.x0, chain.v, chain.lr, chain.ll, chain.rho_cur
    u_sum, u_sq_sum = chain.u_sum, chain.u_sq_sum
    n_chains = u.shape[0]
    for l in range(draws.rho.shape[0]):
        r = draws.rho[l]
        o = draws.offsets[l]
        for c in range(n_chains):
            n0 = rho_cur[c]
            if r > n0:
                x0[c, n0:r] = draws.init_x[c, n0:r]
                v[c, n0:r] = draws.init_v[c, n0:r]
                ll[c, n0:r] = draws.init_ll[c, n0:r]
                evaluate(x0[c, n0:r], v[c, n0:r], u[c], params, memo, lr[c, n0:r])
                rho_cur[c] = r
            lp = scratch.lr[:r]
            evaluate(draws.prop_x[c, o:o + r], draws.prop_v[c, o:o + r], u[c], params, memo, lp)
            proposed = _ordered_sum(lp) / r
            n_acc = state_step(chain.betas[c], lp, draws.prop_x[c, o:o + r],
                               draws.prop_v[c, o:o + r], draws.prop_ll[c, o:o + r],
                               draws.log_u_state[c, o:o + r],
                               x0[c, :r], v[c, :r], lr[c, :r], ll[c, :r],
                               scratch.replaced[:r])
            accepted = False
            if propose_control(u[c], draws.eps[c, l], walk, scratch.u):
                if n_chains == 1 and scratch.guesses.shape[0] > 0:
                    n_guesses = _guess_next(u[0], draws.eps[0], l, walk, scratch.moves_tried,
                                            scratch.moves_accepted, scratch.guesses)
                    anticipate(x0[0, :r], v[0, :r], u[0], scratch.guesses, n_guesses,
                               AcceptanceBound(chain.betas[0], draws.log_u_control[0, l],
                                               _ordered_sum(lr[0, :r])), params, memo)
                lq = scratch.lr[:r]
                evaluate(x0[c, :r], v[c, :r], scratch.u, params, memo, lq)
                if _accept(draws.log_u_control[c, l],
                           control_log_ratio(chain.betas[c], lq, lr[c, :r])):
                    u[c] = scratch.u
                    lr[c, :r] = lq
                    accepted = True
                if c == 0:
                    first = _first_moved(draws.eps[0, l])
                    if first < scratch.moves_tried.shape[0]:
                        scratch.moves_tried[first] += 1
                        scratch.moves_accepted[first] += accepted
            if c == 0:
                trace.accepted_state[l] = n_acc / r
                trace.accepted_control[l] = accepted
                trace.chain[l] = _ordered_sum(lr[0, :r]) / r
                if accepted and walk.statistic_after_move:  # under u^[l], the new control
                    evaluate(draws.prop_x[0, o:o + r], draws.prop_v[0, o:o + r], u[0], params,
                             memo, scratch.lr[:r])
                    proposed = _ordered_sum(scratch.lr[:r]) / r
                trace.proposed[l] = proposed
        if n_chains > 1:
            trace.accepted_swap[l] = swap_step(chain, draws.swap_pair[l], draws.log_u_swap[l], r)
        if draws.average[l]:
            _accumulate_moments(u[0], u_sum, u_sq_sum)


@kernel(inline="always")
def _add_rows(rows_x0, rows_v, rows_which, m, x0, v, which):
    """Rows ``m, m + 1, ...`` of a batch (``rows_*``, :class:`IterationBatch`): the replicates
    ``x0`` ``(n, nx)``, ``v`` ``(n, N, nv)`` under control row ``which``; returns the next free
    row.  (Arrays, not the batch itself, are passed to these helpers: numba counts a reference
    for every array of a structure handed to a function, which costs more than the copy.)"""
    for j in range(x0.shape[0]):    # element loops: cheaper than row slices at these sizes
        for i in range(x0.shape[1]):
            rows_x0[m, i] = x0[j, i]
        for t in range(v.shape[1]):
            for i in range(v.shape[2]):
                rows_v[m, t, i] = v[j, t, i]
        rows_which[m] = which
        m += 1
    return m


@kernel(inline="always")
def _copy_control(u, out):
    """``out[...] = u`` for ``(N, nu)`` arrays, element by element."""
    for t in range(u.shape[0]):
        for i in range(u.shape[1]):
            out[t, i] = u[t, i]


#: when a single chain's call in :func:`run_block_batched` also evaluates the next iteration: up
#: to this rho (while a call's few rows form one chain of dependent operations, twice the rows
#: cost far less than a second call; at large rho they vectorise and cost in proportion), and
#: while the share of recent iterations that changed nothing (:data:`LOOK_AHEAD_MIN_SHARE`, an
#: exponential average with weight :data:`LOOK_AHEAD_WEIGHT`) says the rows will be used.
#: On the car, looking ahead makes hard's later horizons (rho 1-5, two thirds of the iterations
#: change nothing) about a sixth faster; looking ahead at every rho would slow its first horizon's
#: cold chain (rho to 41), and looking ahead whatever the share would slow paper's later horizons
#: (a third change nothing)
LOOK_AHEAD_MAX_RHO = 5
LOOK_AHEAD_MIN_SHARE = 0.5
LOOK_AHEAD_WEIGHT = 0.05


@kernel(cache=False, nogil=True, inline="always")
def run_block_batched(evaluate, evaluate_each, params, memo, walk, chain, draws, trace, scratch):
    """:func:`run_block` (without anticipation) with the evaluations of one iteration of every
    chain gathered into one call of the problem's ``evaluate_each(x0, v, controls, which, params,
    memo, out)`` (:attr:`~ppc_flight.core.model.HorizonProblem.kernel_each`; ``out[b] = log r(c_b,
    controls[which[b]])``), so that the kernel overlaps or vectorises rows that would otherwise be
    evaluated one short call after another.

    One call holds, for every chain, the Algorithm-2 proposals under ``u`` and the current
    replicates under the control proposal ``u'``.  Algorithm 3 evaluates ``u'`` on the replicates
    *after* the Algorithm-2 move, so a second call re-evaluates under ``u'`` the few replicates that
    move replaced (none in most iterations once the replicates fit the reward).  Every decision
    and every diagnostic is then taken exactly as in :func:`run_block`, on the same numbers: a
    row's log-reward depends on that row alone (the ``kernel_each`` contract), so the chains are
    bit-identical to :func:`run_block`'s (tested).  ``scratch.batch`` holds the rows.

    At small rho, while most iterations change nothing (:data:`LOOK_AHEAD_MAX_RHO`), a single
    chain's call also holds the next iteration's rows, as they will be if this iteration's
    control move is rejected and no replicate is replaced (the next proposals under
    the same ``u``, the same replicates under the next ``u'``; every number is drawn in advance):
    when that happens, the next iteration makes no call of its own, and otherwise those rows are
    discarded.  Each evaluated row is the same number either way.
    """
    u, x0, v, lr, ll, rho_cur = chain.u, chain.x0, chain.v, chain.lr, chain.ll, chain.rho_cur
    betas, u_sum, u_sq_sum = chain.betas, chain.u_sum, chain.u_sq_sum
    b = scratch.batch
    rows_x0, rows_v, rows_which, rows_out = b.x0, b.v, b.which, b.out
    controls, inside, replaced, lq = b.controls, b.inside, b.replaced, b.lq
    fix_chain, fix_replicate, ahead = b.fix_chain, b.fix_replicate, b.ahead
    n_chains = u.shape[0]
    n_iter = draws.rho.shape[0]
    single = n_chains == 1
    from_ahead = False     # this iteration's rows were evaluated in the previous one's call
    inside_next = False
    unchanged_share = 1.0  # recent iterations that moved neither the control nor a replicate
    for l in range(n_iter):
        r = draws.rho[l]
        o = draws.offsets[l]
        for c in range(n_chains):
            n0 = rho_cur[c]
            if r > n0:
                x0[c, n0:r] = draws.init_x[c, n0:r]
                v[c, n0:r] = draws.init_v[c, n0:r]
                ll[c, n0:r] = draws.init_ll[c, n0:r]
                evaluate(x0[c, n0:r], v[c, n0:r], u[c], params, memo, lr[c, n0:r])
                rho_cur[c] = r
            if from_ahead:
                inside[0] = inside_next
                _copy_control(controls[2], controls[1])
            else:
                inside[c] = propose_control(u[c], draws.eps[c, l], walk, controls[n_chains + c])
        # a single chain's call also evaluates the next iteration, as it is if this one changes
        # nothing (the same u and replicates, with the rho of this one)
        ahead_made = (not from_ahead and single and r <= LOOK_AHEAD_MAX_RHO
                      and unchanged_share > LOOK_AHEAD_MIN_SHARE and l + 1 < n_iter
                      and draws.rho[l + 1] == r)
        if from_ahead:
            rows_out[:r] = ahead[0, :r]
            if inside[0]:
                rows_out[r:2 * r] = ahead[1, :r]
        elif single and not inside[0] and not ahead_made:   # the proposals alone
            evaluate(draws.prop_x[0, o:o + r], draws.prop_v[0, o:o + r], u[0], params, memo,
                     rows_out[:r])
        else:
            m = 0
            for c in range(n_chains):
                _copy_control(u[c], controls[c])
                m = _add_rows(rows_x0, rows_v, rows_which, m, draws.prop_x[c, o:o + r],
                              draws.prop_v[c, o:o + r], c)
                if inside[c]:
                    m = _add_rows(rows_x0, rows_v, rows_which, m, x0[c, :r], v[c, :r],
                                  n_chains + c)
            m_this = m
            if ahead_made:
                o1 = draws.offsets[l + 1]
                inside_next = propose_control(u[0], draws.eps[0, l + 1], walk, controls[2])
                m = _add_rows(rows_x0, rows_v, rows_which, m, draws.prop_x[0, o1:o1 + r],
                              draws.prop_v[0, o1:o1 + r], 0)
                if inside_next:
                    m = _add_rows(rows_x0, rows_v, rows_which, m, x0[0, :r], v[0, :r], 2)
            evaluate_each(rows_x0[:m], rows_v[:m], controls, rows_which[:m], params, memo,
                          rows_out[:m])
            if ahead_made:
                ahead[0, :r] = rows_out[m_this:m_this + r]
                if inside_next:
                    ahead[1, :r] = rows_out[m_this + r:m_this + 2 * r]
        m = 0
        proposed = 0.0
        n_acc = 0
        for c in range(n_chains):    # Algorithm 2, and the Algorithm-3 evaluations it leaves valid
            lp = rows_out[m:m + r]
            m += r
            n_c = state_step(betas[c], lp, draws.prop_x[c, o:o + r], draws.prop_v[c, o:o + r],
                             draws.prop_ll[c, o:o + r], draws.log_u_state[c, o:o + r],
                             x0[c, :r], v[c, :r], lr[c, :r], ll[c, :r], replaced[c, :r])
            if c == 0:
                proposed, n_acc = _ordered_sum(lp) / r, n_c
            if inside[c]:
                lq[c, :r] = rows_out[m:m + r]
                m += r
        n_fix = 0
        for c in range(n_chains):    # the replaced replicates under u'
            if inside[c]:
                for j in range(r):
                    if replaced[c, j]:
                        fix_chain[n_fix], fix_replicate[n_fix] = c, j
                        n_fix = _add_rows(rows_x0, rows_v, rows_which, n_fix, x0[c, j:j + 1],
                                          v[c, j:j + 1], n_chains + c)
        if n_fix > 0:
            evaluate_each(rows_x0[:n_fix], rows_v[:n_fix], controls, rows_which[:n_fix], params,
                          memo, rows_out[:n_fix])
            for f in range(n_fix):
                lq[fix_chain[f], fix_replicate[f]] = rows_out[f]
        for c in range(n_chains):    # Algorithm 3 and the cold chain's diagnostics
            accepted = False
            if inside[c] and _accept(draws.log_u_control[c, l],
                                     control_log_ratio(betas[c], lq[c, :r], lr[c, :r])):
                u[c] = controls[n_chains + c]
                lr[c, :r] = lq[c, :r]
                accepted = True
            if c == 0:
                trace.accepted_state[l] = n_acc / r
                trace.accepted_control[l] = accepted
                trace.chain[l] = _ordered_sum(lr[0, :r]) / r
                if accepted and walk.statistic_after_move:  # under u^[l], the new control
                    evaluate(draws.prop_x[0, o:o + r], draws.prop_v[0, o:o + r], u[0], params,
                             memo, scratch.lr[:r])
                    proposed = _ordered_sum(scratch.lr[:r]) / r
                trace.proposed[l] = proposed
        if n_chains > 1:
            trace.accepted_swap[l] = swap_step(chain, draws.swap_pair[l], draws.log_u_swap[l], r)
        if draws.average[l]:
            _accumulate_moments(u[0], u_sum, u_sq_sum)
        unchanged = n_acc == 0 and not trace.accepted_control[l]
        unchanged_share += LOOK_AHEAD_WEIGHT * (unchanged - unchanged_share)
        from_ahead = ahead_made and unchanged
