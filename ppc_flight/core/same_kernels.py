"""Compiled inner steps of the SAME planner (paper Algorithms 1-3), all in the log domain.

The planner (:mod:`ppc_flight.core.same`) draws every random number of a block of iterations in
advance and hands the block to :func:`run_block`.  ``run_block`` is one source with two executions:

* compiled with numba, taking the problem's njit log-reward kernel as a first-class function
  (the in-process evaluator: one compiled call per block);
* interpreted (``run_block.py_func``), taking any Python callable with the kernel's signature (the
  process-pool evaluator), while the per-replicate loops stay in the compiled helpers below.

Both consume the same pre-drawn numbers and sum replicate log-rewards in the same order, so they
give bit-identical chains.  ``run_block`` itself is compiled without numba's disk cache: a
first-class function argument makes its cache key depend on the kernel's address in the process,
so a cached entry could never be reused and concurrent processes would race on the cache index;
it is compiled once per process (a few seconds) while every helper and kernel it calls is cached.  Chains are batched over a leading axis K (K > 1: parallel tempering,
chain 0 is the cold chain whose diagnostics are recorded).

Acceptance ratios (``beta`` is the chain's inverse temperature; 1 for the paper's sampler):

    (17)  log a = beta (log r(c', u) - log r(c, u)) + log p(y|x') - log p(y|x)
    (18)  log a = beta (sum_j log r(c_j, u') - sum_j log r(c_j, u))      (symmetric q)
    swap  log a = (beta_i - beta_{i+1}) (S_{i+1} - S_i),   S = sum_j log r(c_j, u)

A NaN ratio arises only when both states are impossible (``-inf - -inf``, e.g. both violate a
state constraint handled by rejection); the move is then accepted so that the chain can leave the
impossible region.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _accept(log_u, log_a):
    return log_u < log_a or np.isnan(log_a)


@njit(cache=True)
def _ordered_sum(a):
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i]
    return s


@njit(cache=True)
def state_step(beta, lp, px, pv, pll, log_u, x0, v, lr, ll):
    """Algorithm 2 for ``rho`` replicates in place: proposal ``(px, pv)`` with log-reward ``lp`` and
    log-likelihood ``pll`` replaces ``(x0, v, lr, ll)`` row-wise where (17) accepts.
    Returns the number accepted.  Shapes: ``lp, pll, log_u, lr, ll`` ``(rho,)``,
    ``px, x0`` ``(rho, nx)``, ``pv, v`` ``(rho, N, nv)``."""
    n = 0
    for j in range(lp.shape[0]):
        log_a = beta * (lp[j] - lr[j]) + (pll[j] - ll[j])
        if _accept(log_u[j], log_a):
            x0[j] = px[j]
            v[j] = pv[j]
            lr[j] = lp[j]
            ll[j] = pll[j]
            n += 1
    return n


@njit(cache=True)
def propose_control(u, eps, step, u_low, u_high, reflect, out):
    """Random-walk proposal ``out = u + step * eps`` (``u, eps, out`` ``(N, nu)``, ``step, u_low,
    u_high`` ``(nu,)``).  ``reflect`` False: returns False if it leaves the control box (rejected,
    paper Section 4).  ``reflect`` True: every component is folded back into ``[u_low, u_high]``
    at the faces (mirror images, period ``2 (u_high - u_low)``) and True is returned; with
    independent, per-component symmetric increments the folded kernel is still symmetric,
    q(u'|u) = q(u|u'), so (18) is unchanged."""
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


@njit(cache=True)
def control_log_ratio(beta, lq, lr):
    """(18) with a symmetric proposal: ``beta * (sum lq - sum lr)`` over the rho replicates."""
    return beta * (_ordered_sum(lq) - _ordered_sum(lr))


@njit(cache=True)
def swap_step(i, log_u, betas, u, x0, v, lr, ll, rho):
    """Parallel-tempering exchange of the whole states of chains ``i`` and ``i + 1``."""
    s_i = _ordered_sum(lr[i, :rho])
    s_j = _ordered_sum(lr[i + 1, :rho])
    if not _accept(log_u, (betas[i] - betas[i + 1]) * (s_j - s_i)):
        return False
    _swap_rows(u, i)
    _swap_rows(x0, i)
    _swap_rows(v, i)
    _swap_rows(lr, i)
    _swap_rows(ll, i)
    return True


@njit(cache=True)
def _swap_rows(a, i):
    tmp = a[i].copy()
    a[i] = a[i + 1]
    a[i + 1] = tmp


@njit(cache=False)
def run_block(evaluate, params, betas, rho, offsets,
              u, x0, v, lr, ll, rho_cur,
              init_x, init_v, init_ll,
              prop_x, prop_v, prop_ll, log_u_state,
              eps, step, u_low, u_high, reflect, log_u_control,
              swap_pair, log_u_swap,
              out_proposed, out_chain, out_acc_control, out_acc_state, out_swap,
              average, u_sum, scratch_lr, scratch_u):
    """Run SAME iterations ``l = 0..L-1`` of one block (Algorithm 1, lines 3-6) in place.

    Chain state (mutated): ``u`` ``(K, N, nu)``, ``x0`` ``(K, R, nx)``, ``v`` ``(K, R, N, nv)``,
    ``lr``/``ll`` ``(K, R)`` log-reward under the chain's ``u`` / log-likelihood, ``rho_cur`` ``(K,)``
    replicates in use (R is the capacity).  Pre-drawn randomness: ``init_*`` (new replicates,
    indexed by slot, Algorithm 2 line 1), ``prop_*``/``log_u_state`` ``(K, S, ...)`` the independent
    proposals of iteration ``l`` at ``offsets[l]:offsets[l]+rho[l]``, ``eps`` ``(K, L, N, nu)``,
    ``log_u_control`` ``(K, L)``, ``reflect`` (bool, control-box handling of
    :func:`propose_control`), ``swap_pair``/``log_u_swap`` ``(L,)``.  Outputs per iteration
    (cold chain): the Figure-2 statistic ``mean_j log r(c~(j), u^[l-1])`` of the proposals, the
    chain's ``mean_j log r(c^[l](j), u^[l])``, control acceptance, fraction of replicates accepted,
    swap acceptance.  Where ``average[l]`` is set, the cold chain's ``u`` after the iteration is
    added to ``u_sum`` ``(N, nu)`` (for the mean-of-final-phase estimate).  ``evaluate(x0, v, u,
    params, out)`` is the log-reward kernel.
    """
    n_chains = u.shape[0]
    for l in range(rho.shape[0]):
        r = rho[l]
        o = offsets[l]
        for c in range(n_chains):
            n0 = rho_cur[c]
            if r > n0:
                x0[c, n0:r] = init_x[c, n0:r]
                v[c, n0:r] = init_v[c, n0:r]
                ll[c, n0:r] = init_ll[c, n0:r]
                evaluate(x0[c, n0:r], v[c, n0:r], u[c], params, lr[c, n0:r])
                rho_cur[c] = r
            lp = scratch_lr[:r]
            evaluate(prop_x[c, o:o + r], prop_v[c, o:o + r], u[c], params, lp)
            if c == 0:
                out_proposed[l] = _ordered_sum(lp) / r
            n_acc = state_step(betas[c], lp, prop_x[c, o:o + r], prop_v[c, o:o + r],
                               prop_ll[c, o:o + r], log_u_state[c, o:o + r],
                               x0[c, :r], v[c, :r], lr[c, :r], ll[c, :r])
            accepted = False
            if propose_control(u[c], eps[c, l], step, u_low, u_high, reflect, scratch_u):
                lq = scratch_lr[:r]
                evaluate(x0[c, :r], v[c, :r], scratch_u, params, lq)
                if _accept(log_u_control[c, l], control_log_ratio(betas[c], lq, lr[c, :r])):
                    u[c] = scratch_u
                    lr[c, :r] = lq
                    accepted = True
            if c == 0:
                out_acc_state[l] = n_acc / r
                out_acc_control[l] = accepted
                out_chain[l] = _ordered_sum(lr[0, :r]) / r
        if n_chains > 1:
            out_swap[l] = swap_step(swap_pair[l], log_u_swap[l], betas, u, x0, v, lr, ll, r)
        if average[l]:
            u_sum += u[0]
