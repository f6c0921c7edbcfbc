"""Car dynamics (19)-(20): slope, energy conservation of the model as written, numba vs an
independent numpy implementation, and the DP reference against exhaustive search."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

from ppc_flight.carhill import dp, dynamics
from ppc_flight.carhill.numpy_reference import log_reward_numpy
from ppc_flight.carhill.problem import CarHorizon, CarModel
from ppc_flight.core import log_reward


@pytest.mark.parametrize("z", [-0.9, -0.5, -0.1, 0.0, 0.2, 0.7, 1.0])
def test_slope_is_the_derivative_of_the_height(z):
    h = 1e-6
    fd = (dynamics.height(z + h) - dynamics.height(z - h)) / (2 * h) if z != 0 else \
        (dynamics.height(h) - dynamics.height(0.0)) / h
    assert abs(dynamics.slope(z) - fd) < 1e-5


def test_one_euler_step_is_the_papers_difference_equation(tiny_car):
    """x_k = F x_{k-1} + G a with F = [[1, D], [0, 1]], G = [D^2/2, D], a from (20) at x_{k-1}."""
    p = dynamics.pack_params(replace(tiny_car.model, dt_s=0.1, control_interval_s=0.1),
                             tiny_car.reward, "none")
    z, zd, u, v = 0.3, -0.4, 2.5, 0.07
    hp = (1 + 5 * z * z) ** -1.5
    a = u / np.sqrt(1 + hp ** 2) - 9.81 * (hp + v * np.sign(zd)) / (1 + hp ** 2)  # Coulomb (hard)
    expected = np.array([[1, 0.1], [0, 1]]) @ [z, zd] + np.array([0.005, 0.1]) * a
    got = dynamics.interval(z, zd, u, v, p)
    assert np.allclose(got[:2], expected, rtol=0, atol=1e-15) and got[2] == 0.0


def _potential(z, g=9.81):
    """U(z) = int_0^z g h'/(1 + h'^2): (20) without friction and thrust is zddot = -U'(z)."""
    return quad(lambda s: g * dynamics.slope(s) / (1 + dynamics.slope(s) ** 2), 0.0, z)[0]


def test_energy_of_the_model_is_conserved_to_the_euler_order(tiny_car):
    cfg = replace(tiny_car, model=replace(tiny_car.model, friction_mean=0.0, plant_bounds="none"))
    drifts = []
    for dt in (0.02, 0.01, 0.005):
        c = replace(cfg, model=replace(cfg.model, dt_s=dt, control_interval_s=0.1))
        p = dynamics.pack_params(c.model, c.reward, "none")
        x0 = np.array([-0.9, 0.0])
        traj = dynamics.trajectory(x0, np.zeros(20), np.zeros(20), p)   # 2 s of swinging
        e = 0.5 * traj[:, 1] ** 2 + np.array([_potential(z) for z in traj[:, 0]])
        assert np.ptp(traj[:, 0]) > 0.5  # it really swings
        drifts.append(np.max(np.abs(e - e[0])))
    assert drifts[2] < 0.15 * abs(_potential(-0.9))  # measured 0.068 at dt = 0.005 over 2 s
    assert 1.6 < drifts[0] / drifts[1] < 2.4 and 1.6 < drifts[1] / drifts[2] < 2.4  # first order


@pytest.mark.parametrize("friction", ["position", "coulomb"])
def test_numba_log_reward_equals_independent_numpy(tiny_car, friction):
    cfg = replace(tiny_car, model=replace(tiny_car.model, friction=friction),
                  reward=replace(tiny_car.reward, constraint="reject"))
    problem = CarHorizon(cfg)
    rng = np.random.default_rng(0)
    x0 = np.column_stack([rng.uniform(-0.9, 0.9, 64), rng.uniform(-1.5, 1.5, 64)])
    v = problem.sample_disturbances(64, rng)
    rejected = 0
    for _ in range(10):
        u = rng.uniform(-4, 4, (20, 1)) + rng.choice([-2.0, 2.0])
        a, b = log_reward(problem, x0, v, np.clip(u, -4, 4)), log_reward_numpy(cfg, x0, v, np.clip(u, -4, 4))
        assert np.array_equal(np.isinf(a), np.isinf(b))
        assert np.allclose(a[np.isfinite(a)], b[np.isfinite(b)], rtol=1e-12, atol=1e-10)
        rejected += np.isinf(a).sum()
    assert rejected > 0  # the state-constraint rejection is exercised


@pytest.mark.parametrize("constraint", ["none", "reject", "penalty", "clamp"])
def test_a_replicates_log_reward_does_not_depend_on_its_batch(tiny_car, constraint):
    """The kernel vectorises its Euler step from ``SPLIT_LOOPS_FROM`` replicates on and keeps one
    loop below: each replicate gets the same bits alone as in a batch of 48, for every treatment
    of the state box (states inside and outside it)."""
    cfg = replace(tiny_car, reward=replace(tiny_car.reward, constraint=constraint))
    problem = CarHorizon(cfg)
    rng = np.random.default_rng(4)
    x0 = np.column_stack([rng.uniform(-1.1, 1.1, 48), rng.uniform(-2.2, 2.2, 48)])
    v = problem.sample_disturbances(48, rng)
    assert 48 >= dynamics.SPLIT_LOOPS_FROM > 1
    for _ in range(3):
        u = np.clip(rng.uniform(-4, 4, (20, 1)) + rng.choice([-2.0, 2.0]), -4, 4)
        batch = log_reward(problem, x0, v, u)
        alone = np.array([log_reward(problem, x0[b:b + 1], v[b:b + 1], u)[0] for b in range(48)])
        np.testing.assert_array_equal(batch, alone)
        assert np.isfinite(batch).any()


def _box_by_definition(z, zd, mode, p):
    """The state box of the car, written with branches (independent of the
    kernel's branch-free form)."""
    inside = p.z_lo <= z <= p.z_hi and p.zdot_lo <= zd <= p.zdot_hi
    if mode == "none" or inside:
        return z, zd, 0.0
    if mode == "reject":
        return z, zd, np.inf
    ez = max(z - p.z_hi, p.z_lo - z, 0.0)
    ezd = max(zd - p.zdot_hi, p.zdot_lo - zd, 0.0)
    if mode == "penalty":
        return z, zd, p.penalty_weight * (ez * ez + ezd * ezd)
    if ez > 0.0:                                 # clamp: a wall; hitting it stops the car
        z, zd = min(max(z, p.z_lo), p.z_hi), 0.0
    return z, min(max(zd, p.zdot_lo), p.zdot_hi), 0.0


@pytest.mark.parametrize("open_top", [False, True])
@pytest.mark.parametrize("mode", ["none", "reject", "penalty", "clamp"])
def test_the_box_treatment_is_its_definition_inside_on_and_outside_the_box(tiny_car, mode,
                                                                          open_top):
    """``bound`` (branch-free, so that the replicate loop vectorises) returns bit for bit what the
    definition returns, for states inside the box, exactly on its faces and beyond them."""
    p = dynamics.pack_params(tiny_car.model, tiny_car.reward, mode, open_top=open_top)
    lo, hi = tiny_car.model.z_bounds
    dlo, dhi = tiny_car.model.zdot_bounds
    zs = [lo - 0.3, lo - 1e-12, lo, 0.0, 0.37, hi, hi + 1e-12, hi + 0.2]
    zds = [dlo - 0.5, dlo, -0.1, 0.0, 0.2, dhi, dhi + 1e-9, dhi + 0.7]
    outside = 0
    for z in zs:
        for zd in zds:
            got = dynamics.bound(z, zd, dynamics.BOUND_MODES[mode], p)
            want = _box_by_definition(z, zd, mode, p)
            assert got == want, (z, zd)
            outside += want != (z, zd, 0.0)
    assert outside > 0 or mode == "none"


@pytest.mark.parametrize("constraint", ["none", "reject", "penalty", "clamp"])
def test_each_replicate_under_its_own_control_gets_the_bits_of_the_shared_kernel(tiny_car,
                                                                                  constraint):
    """``kernel_each`` (a control trajectory per replicate, what the batched SAME iteration
    calls) gives each row exactly what ``kernel`` gives it alone under that row's control, in
    batches below and above the vectorised size."""
    cfg = replace(tiny_car, reward=replace(tiny_car.reward, constraint=constraint))
    problem = CarHorizon(cfg)
    rng = np.random.default_rng(6)
    controls = np.clip(rng.uniform(-4, 4, (5, 20, 1)) + rng.choice([-2.0, 2.0], (5, 1, 1)), -4, 4)
    finite = 0
    for n in (1, dynamics.SPLIT_LOOPS_FROM - 1, dynamics.SPLIT_LOOPS_FROM, 30):
        x0 = np.column_stack([rng.uniform(-1.1, 1.1, n), rng.uniform(-2.2, 2.2, n)])
        v = problem.sample_disturbances(n, rng)
        which = rng.integers(0, 5, n)
        each = np.empty(n)
        problem.kernel_each(x0, v, controls, which, problem.params, problem.new_memo(), each)
        alone = [log_reward(problem, x0[b:b + 1], v[b:b + 1], controls[which[b]])[0]
                 for b in range(n)]
        np.testing.assert_array_equal(each, alone)
        finite += np.isfinite(each).sum()
    assert finite > 0


@pytest.mark.parametrize("mode", ["none", "reject", "penalty", "clamp"])
def test_the_batched_transition_is_one_interval_of_each_row(tiny_car, mode):
    """``step_batch`` (the filter's transition: the rows vectorise from ``SPLIT_LOOPS_FROM`` on)
    gives each row, bit for bit, the state and box cost of :func:`interval` (the scalar loop
    the DP uses), inside and outside the box, in batches below and above the vectorised size."""
    p = dynamics.pack_params(tiny_car.model, tiny_car.reward, mode)
    rng = np.random.default_rng(8)
    costly = 0
    for n in (1, dynamics.SPLIT_LOOPS_FROM - 1, dynamics.SPLIT_LOOPS_FROM, 40):
        x = np.column_stack([rng.uniform(-1.1, 1.1, n), rng.uniform(-2.2, 2.2, n)])
        u, fric = rng.uniform(-4, 4, n), rng.normal(0.05, 0.02, n)
        out = np.empty_like(x)
        cost = dynamics.step_batch(x, u, fric, p, out)
        for b in range(n):
            z, zd, c = dynamics.interval(x[b, 0], x[b, 1], u[b], fric[b], p)
            assert (out[b, 0], out[b, 1]) == (z, zd) and np.array_equal(cost[b], c), (n, b)
            assert np.signbit(cost[b]) == np.signbit(c)
            costly += c != 0.0
    assert costly > 0 or mode in ("none", "clamp")


def test_dp_horizon_optimum_equals_exhaustive_bang_bang_search(tiny_car):
    cfg = replace(tiny_car, planner=replace(tiny_car.planner, horizon=6))
    problem = CarHorizon(cfg)
    x0 = np.asarray(cfg.model.start)
    levels = (-4.0, 0.0, 4.0)
    best = max(problem.deterministic_log_reward(x0, np.array(seq)[:, None])
               for seq in itertools.product(levels, repeat=6))
    result = dp.horizon_optimum(cfg, cells=(800, 800), levels=3)
    assert result.value == pytest.approx(best, abs=1e-9)
    assert problem.deterministic_log_reward(x0, result.u) == pytest.approx(result.value, abs=1e-9)


def test_dp_minimum_time_is_reached_by_its_own_controls_and_not_earlier_by_bang_bang(tiny_car):
    cfg = replace(tiny_car, model=replace(tiny_car.model, start=(0.5, 1.0)))
    res = dp.minimum_time(cfg, cells=(400, 400), levels=3)
    k = res.u.shape[0]                      # the time reported is the controls' own duration
    assert res.value == pytest.approx(k * cfg.model.control_interval_s, rel=1e-12)
    assert res.states.shape == (k + 1, 2)
    g = np.asarray(cfg.reward.goal)
    assert np.all(np.abs(res.states[-1] - g) <= [cfg.experiment.goal_z_tol, cfg.experiment.goal_zdot_tol])
    model = CarModel(replace(cfg, model=replace(cfg.model, friction_std=0.0)))
    rng = np.random.default_rng(0)
    for seq in itertools.product((-4.0, 0.0, 4.0), repeat=k - 1):   # nothing reaches it sooner
        x = np.asarray(cfg.model.start)[None]
        for t, u in enumerate(seq):
            x = model.sample_transition(x, np.array([u]), rng)
            assert not (abs(x[0, 0] - g[0]) <= cfg.experiment.goal_z_tol and
                        abs(x[0, 1] - g[1]) <= cfg.experiment.goal_zdot_tol)


def test_dp_lattice_refinement_converges(tiny_car):
    rows = dp.grid_convergence(tiny_car, lattices=((50, 50, 9), (100, 100, 17), (200, 200, 33)))
    values = [r["horizon_log_reward"] for r in rows]
    assert values[2] >= values[0] - 0.5  # no worse when refined (achievable plans)
    assert abs(values[2] - values[1]) < abs(values[1] - values[0]) + 0.5


@pytest.mark.parametrize("coulomb", [False, True])
def test_acceleration_is_the_printed_form_to_rounding(tiny_car, coulomb):
    """(20) as printed, u/(m sqrt(1 + h'^2)) - g (h' + v s)/(1 + h'^2), on both sides of z = 0 and
    across the hill top; the kernel's rearranged form agrees to a few units in the last place."""
    model = replace(tiny_car.model, friction="coulomb" if coulomb else "position", mass_kg=1.3)
    p = dynamics.pack_params(model, tiny_car.reward, "none")
    rng = np.random.default_rng(3)
    worst = 0.0
    for z in np.concatenate([rng.uniform(-1.2, 1.2, 2000), [-1.0, -0.5, -1e-12, 0.0, 1e-12, 1.0]]):
        zd, u, v = rng.uniform(-2, 2), rng.uniform(-5, 5), rng.uniform(0, 0.2)
        hp = dynamics.slope(z)
        d = 1.0 + hp * hp
        s = np.sign(zd) if coulomb else np.sign(z)
        printed = u / (1.3 * np.sqrt(d)) - 9.81 * (hp + v * s) / d
        scale = abs(u) / np.sqrt(d) + 9.81 * (abs(hp) + v) / d
        worst = max(worst, abs(dynamics.acceleration(z, zd, u, v, p) - printed) / scale)
    assert worst < 8 * np.finfo(float).eps, worst
