"""Corridor DP: equals brute-force enumeration; turn table; narrow-corridor refusal."""

import functools
import itertools
import math

import numpy as np
import pytest

from ppc_flight.errors import PPCInputError
from ppc_flight.terrain.lateral import (LENGTH_TIE_BREAK, corridor_dp, make_grid,
                                        optimise_lateral)
from ppc_flight.terrain.synthetic import synthetic_terrain


def _turn_ok(j_seq, du, dv, radius):
    """Independent geometry: every vertex's tangent arc fits in half of both adjacent segments."""
    pts = np.column_stack([du * np.arange(len(j_seq)), dv * np.asarray(j_seq, float)])
    seg = np.diff(pts, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    for k in range(len(seg) - 1):
        theta = abs(heading[k + 1] - heading[k])
        if radius * math.tan(theta / 2) > min(length[k], length[k + 1]) / 2 + 1e-9:
            return False
    return True


def _brute_force(seg_cost, n_stages, n_half, max_slope, ok):
    best, best_path = np.inf, None
    for mid in itertools.product(range(-n_half, n_half + 1), repeat=n_stages - 1):
        path = (0,) + mid + (0,)
        d = np.diff(path)
        if np.abs(d).max(initial=0) > max_slope or not ok(path):
            continue
        c = sum(seg_cost(k, path[k], path[k + 1]) for k in range(n_stages))
        if c < best:
            best, best_path = c, path
    return best, best_path


@pytest.mark.parametrize("seed", range(3))
def test_dp_equals_brute_force_on_random_costs(seed):
    rng = np.random.default_rng(seed)
    n_stages, n_half, max_slope = 5, 2, 4
    du, dv, radius = 100.0, 40.0, 150.0
    cost = rng.uniform(0.0, 1.0, (n_stages, 2 * n_half + 1, 2 * max_slope + 1))
    for jj, dd in itertools.product(range(2 * n_half + 1), range(2 * max_slope + 1)):
        if abs(jj - n_half + dd - max_slope) > n_half:
            cost[:, jj, dd] = np.inf
    grid = make_grid((0.0, 0.0), (n_stages * du, 0.0), n_half * dv, dv, du, radius, 80.0)
    assert (grid.n_stages, grid.n_half, grid.max_slope) == (n_stages, n_half, max_slope)
    path, total = corridor_dp(cost, grid.allowed_turns(radius), n_half, max_slope)
    best, best_path = _brute_force(lambda k, a, b: cost[k, a + n_half, b - a + max_slope],
                                   n_stages, n_half, max_slope,
                                   lambda p: _turn_ok(p, du, dv, radius))
    assert total == pytest.approx(best, abs=1e-12)
    assert tuple(path) == best_path


def test_optimiser_on_terrain_equals_brute_force_with_dense_costs():
    terrain = synthetic_terrain(np.random.default_rng(7), size_m=(5000.0, 3000.0), resolution_m=100.0,
                                ridge_spacing_m=800.0)
    a = (terrain.x0_m + 1000.0, terrain.y0_m + 1500.0)
    b = (terrain.x0_m + 4000.0, terrain.y0_m + 1500.0)
    radius = 400.0
    grid = make_grid(a, b, 300.0, 100.0, 500.0, radius, 60.0)
    n_stages, n_half, max_slope = grid.n_stages, grid.n_half, grid.max_slope
    assert (n_stages, n_half) == (6, 3)
    t = np.linspace(0.0, 1.0, 4001)

    @functools.lru_cache(maxsize=None)
    def seg_cost(k, j0, j1):        # independent: dense trapezoid mean of the bilinear terrain
        e0, n0 = grid.points(k, j0)
        e1, n1 = grid.points(k + 1, j1)
        z = terrain.elevation_m(e0 + t * (e1 - e0), n0 + t * (n1 - n0))
        length = math.hypot(grid.stage_m, (j1 - j0) * grid.lateral_step_m)
        return np.trapezoid(z, t) * grid.stage_m + LENGTH_TIE_BREAK * (length - grid.stage_m)

    best, best_path = _brute_force(seg_cost, n_stages, n_half, max_slope,
                                   lambda p: _turn_ok(p, grid.stage_m, grid.lateral_step_m, radius))
    path, mean_cost, straight = optimise_lateral(terrain, grid, radius)
    assert tuple(path) == best_path
    assert mean_cost * grid.length_m == pytest.approx(best, rel=1e-6)
    assert mean_cost <= straight


def test_turn_table_matches_geometry():
    radius, du, dv = 955.0, 586.0, 90.0
    grid = make_grid((0.0, 0.0), (30 * du, 0.0), 2000.0, dv, du, radius, 60.0)
    allowed = grid.allowed_turns(radius)
    for d0, d1 in itertools.product(range(-grid.max_slope, grid.max_slope + 1), repeat=2):
        expect = _turn_ok([0, d0, d0 + d1], du, dv, radius)
        assert allowed[d0 + grid.max_slope, d1 + grid.max_slope] == expect


def test_corridor_too_narrow_for_turn_limit_is_refused():
    with pytest.raises(PPCInputError, match="corridor_m = 50 is too narrow for the turn limit"):
        make_grid((0.0, 0.0), (4000.0, 0.0), 50.0, 100.0, 0.0, 955.0, 60.0)
    # a stage much shorter than the turn radius allows: one lateral step already turns too much
    with pytest.raises(PPCInputError, match="too narrow for the turn limit"):
        make_grid((0.0, 0.0), (4000.0, 0.0), 500.0, 100.0, 100.0, 5000.0, 60.0)
