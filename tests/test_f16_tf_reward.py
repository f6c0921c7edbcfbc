"""Each reward/penalty term of the F-16 terrain-following horizon problem (tf_config docstring)."""

import math

import numpy as np
import pytest

from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.trim import trim_level, trim_turn
from ppc_flight.core.model import log_reward
from ppc_flight.terrain_following.reward import position_penalty, state_penalty
from ppc_flight.terrain_following.rollout import load_factor
from f16_tf_cases import GROUND_M, VT_FPS, flat_terrain, small_config, straight_problem

FT = 0.3048


@pytest.fixture(scope="module")
def case():
    cfg = small_config()
    problem, x0, u_trim = straight_problem(cfg, flat_terrain())
    return cfg, problem, x0, u_trim


def _pos(problem, pn_ft, pe_ft, h_ft, t_s):
    return position_penalty(pn_ft, pe_ft, h_ft, t_s, problem.params)


def test_position_terms_zero_on_reference_and_quadratic_off_it(case):
    cfg, problem, x0, _ = case
    r = cfg.reward
    t = 3.2
    pn = VT_FPS * t                       # on the reference at time t
    h = (GROUND_M + 100.0) / FT
    assert _pos(problem, pn, 0.0, h, t) == pytest.approx(0.0, abs=1e-18)
    # 25 m east: (25 / horizontal_scale)^2; the same along-track (reference at the same time)
    assert _pos(problem, pn, 25.0 / FT, h, t) == pytest.approx((25.0 / r.horizontal_scale_m) ** 2)
    assert _pos(problem, pn + 25.0 / FT, 0.0, h, t) == pytest.approx((25.0 / r.horizontal_scale_m) ** 2)
    # 3 m above: vertical term only
    assert _pos(problem, pn, 0.0, h + 3.0 / FT, t) == pytest.approx((3.0 / r.vertical_scale_m) ** 2)
    # below within the allowance: vertical term only; beyond it: + the below-reference hinge
    d = r.below_ref_limit_m - 1.0
    assert _pos(problem, pn, 0.0, h - d / FT, t) == pytest.approx((d / r.vertical_scale_m) ** 2)
    d = r.below_ref_limit_m + 4.0
    assert _pos(problem, pn, 0.0, h - d / FT, t) == pytest.approx(
        (d / r.vertical_scale_m) ** 2 + (4.0 / r.below_ref_scale_m) ** 2)


def test_ground_clearance_and_off_dem(case):
    cfg, problem, _, _ = case
    r = cfg.reward
    t = 3.2
    pn = VT_FPS * t
    ref_alt = GROUND_M + 100.0
    for agl in (r.min_clearance_m + 5.0, r.min_clearance_m - 10.0, 2.0):
        h = (GROUND_M + agl) / FT
        expect = ((GROUND_M + agl - ref_alt) / r.vertical_scale_m) ** 2
        expect += ((ref_alt - GROUND_M - agl - r.below_ref_limit_m) / r.below_ref_scale_m) ** 2
        expect += (max(0.0, r.min_clearance_m - agl) / r.clearance_scale_m) ** 2
        assert _pos(problem, pn, 0.0, h, t) == pytest.approx(expect, rel=1e-12)
    far = 1e6  # ft: outside the DEM
    assert _pos(problem, pn, far, ref_alt / FT, t) == pytest.approx(
        r.off_dem_penalty + (far * FT / r.horizontal_scale_m) ** 2)


def test_state_hinges(case):
    cfg, problem, x0, _ = case
    r = cfg.reward
    s = x0[:sl.NX].copy()
    p = problem.params.reward
    assert state_penalty(s, 1.0, p) == 0.0
    sc = math.radians(r.attitude_scale_deg)
    for idx, value_deg, limit_deg in ((sl.PHI, r.max_bank_deg + 5.0, r.max_bank_deg),
                                      (sl.PHI, -r.max_bank_deg - 5.0, r.max_bank_deg),
                                      (sl.THETA, r.max_pitch_deg + 3.0, r.max_pitch_deg),
                                      (sl.ALPHA, r.alpha_max_deg + 1.0, r.alpha_max_deg),
                                      (sl.ALPHA, r.alpha_min_deg - 2.0, -r.alpha_min_deg),
                                      (sl.BETA, -r.max_sideslip_deg - 1.5, r.max_sideslip_deg)):
        q = s.copy()
        q[sl.ALPHA] = 0.0
        q[idx] = math.radians(value_deg)
        excess = math.radians(abs(value_deg) - limit_deg)
        assert state_penalty(q, 1.0, p) == pytest.approx((excess / sc) ** 2, rel=1e-12), idx
    assert state_penalty(s, r.nz_max + 1.0, p) == pytest.approx((1.0 / r.nz_scale) ** 2)
    assert state_penalty(s, r.nz_min - 0.5, p) == pytest.approx((0.5 / r.nz_scale) ** 2)
    assert state_penalty(s, r.nz_max - 0.1, p) == 0.0


def _nz_independent(x, xd, omega):
    """Body-z load factor of a level turn at rate ``omega`` from the earth-frame specific force
    (centripetal acceleration minus gravity) and the Euler-angle DCM."""
    a_n, a_e = -omega * xd[sl.PE], omega * xd[sl.PN]       # d/dt of the horizontal velocity
    f = np.array([a_n, a_e, -sl.G_FPS2])                      # NED specific force
    ph, th, ps = x[sl.PHI], x[sl.THETA], x[sl.PSI]
    z_b = np.array([math.cos(ph) * math.sin(th) * math.cos(ps) + math.sin(ph) * math.sin(ps),
                    math.cos(ph) * math.sin(th) * math.sin(ps) - math.sin(ph) * math.cos(ps),
                    math.cos(ph) * math.cos(th)])
    return -float(f @ z_b) / sl.G_FPS2


def test_load_factor_level_and_coordinated_turn():
    t = trim_level(VT_FPS, 1000.0)
    xd = sl.derivative(t.x, t.u)
    # level: the body-z share of 1 g is cos(theta)
    assert load_factor(t.x, xd, sl.G_FPS2) == pytest.approx(math.cos(t.x[sl.THETA]), abs=1e-9)
    omega = 0.2
    turn = trim_turn(VT_FPS, 1000.0, omega)
    xd = sl.derivative(turn.x, turn.u)
    expect = _nz_independent(turn.x, xd, omega)
    assert expect > 1.5
    assert load_factor(turn.x, xd, sl.G_FPS2) == pytest.approx(expect, rel=1e-6)


def test_trimmed_hold_has_small_log_reward_and_a_dive_is_penalised(case):
    cfg, problem, x0, u_trim = case
    n = cfg.planner.horizon
    v = np.zeros((1, n, 3))
    u = np.tile(u_trim, (n, 1))
    hold = log_reward(problem, x0[None], v, u)[0]
    assert -0.5 < hold <= 0.0     # on the reference, trimmed: nearly no deviation
    dive = u.copy()
    dive[:, sl.ELEVATOR] += 3.0   # nose down: below the reference, towards the ground
    assert log_reward(problem, x0[None], v, dive)[0] < hold - 10.0


def test_shipped_config_is_the_default_and_bad_values_are_named(tmp_path):
    from ppc_flight.errors import ConfigError
    from ppc_flight.terrain_following.config import TFConfig, load_config

    assert load_config() == TFConfig()
    bad = tmp_path / "bad.toml"
    bad.write_text("[reward]\nnz_max = 20.0\n")
    with pytest.raises(ConfigError, match=r"reward\.nz_max = 20\.0 is out of range"):
        load_config(bad)
    bad.write_text("[model]\ndt_s = 0.03\n")
    with pytest.raises(ConfigError, match="whole multiple"):
        load_config(bad)
    bad.write_text("[model]\nfar_dt_s = 0.03\n")
    with pytest.raises(ConfigError, match="whole multiple of far_dt_s = 0.03"):
        load_config(bad)
    bad.write_text("[model]\nfar_from = 0\n")
    with pytest.raises(ConfigError, match=r"model\.far_from = 0 is out of range"):
        load_config(bad)
