"""Actuator model: exact lag solution, rate and position limits, batch behaviour, validation."""

import math

import numpy as np
import pytest

from ppc_flight.util.validation import from_mapping
from ppc_flight.errors import ConfigError
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.actuators import ActuatorConfig, actuator_step

ACT = ActuatorConfig()
ARGS = (ACT.tau_s_array(), ACT.rate_array(), ACT.lo_array(), ACT.hi_array())


def run(pos, cmd, dt, n):
    for _ in range(n):
        pos = actuator_step(pos, cmd, dt, *ARGS)
    return pos


def test_small_step_follows_the_exact_first_order_lag_for_any_dt():
    cmd = np.array([[0.3, 0.5, -0.5, 0.5]])   # small: the rate limit never binds
    for dt, n in ((1 / 120, 60), (0.02, 25)):
        out = run(np.zeros((1, 4)), cmd, dt, n)
        expect = 0.5 * (1.0 - math.exp(-n * dt / ACT.tau_s))
        np.testing.assert_allclose(out[0, 1:], [expect, -expect, expect], rtol=1e-12)
        assert out[0, 0] == 0.3   # throttle passes through


def test_large_step_moves_at_the_rate_limit():
    cmd = np.array([[0.0, 20.0, -20.0, 25.0]])
    out = run(np.zeros((1, 4)), cmd, 0.01, 10)   # 0.1 s
    np.testing.assert_allclose(out[0, 1:], [6.0, -8.0, 12.0], rtol=1e-12)


def test_position_limits_and_the_book_limits_agree():
    np.testing.assert_array_equal(ACT.lo_array(), sl.U_MIN)
    np.testing.assert_array_equal(ACT.hi_array(), sl.U_MAX)
    out = run(np.zeros((1, 4)), np.array([[2.0, 40.0, -40.0, 40.0]]), 0.05, 100)
    np.testing.assert_array_equal(out[0], [1.0, 25.0, -21.5, 30.0])


def test_batch_rows_are_independent():
    rng = np.random.default_rng(0)
    pos = rng.uniform(-10, 10, (5, 4))
    pos[:, 0] = rng.uniform(0, 1, 5)
    cmd = rng.uniform(-20, 20, (5, 4))
    cmd[:, 0] = rng.uniform(0, 1, 5)
    both = actuator_step(pos, cmd, 0.02, *ARGS)
    for b in range(5):
        np.testing.assert_array_equal(both[b], actuator_step(pos[b:b + 1], cmd[b:b + 1], 0.02,
                                                             *ARGS)[0])


def test_zero_time_constant_and_bad_config():
    act = ActuatorConfig(tau_s=0.0, elevator_rate_dps=1e9)
    out = actuator_step(np.zeros((1, 4)), np.array([[0.0, 7.0, 0.0, 0.0]]), 0.01,
                        act.tau_s_array(), act.rate_array(), act.lo_array(), act.hi_array())
    assert out[0, 1] == 7.0
    with pytest.raises(ConfigError, match="aileron_rate_dps = -1.0 is out of range"):
        ActuatorConfig(aileron_rate_dps=-1.0)
    with pytest.raises(ConfigError, match="unknown field"):
        from_mapping(ActuatorConfig, {"tau": 0.1})
