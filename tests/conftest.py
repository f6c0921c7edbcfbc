"""Shared test fixtures: small, fast configurations."""

from __future__ import annotations

from dataclasses import replace

import pytest

from ppc_flight.carhill.config import CarHillConfig, load_config
from ppc_flight.core.schedules import StepSchedule


@pytest.fixture
def tiny_car() -> CarHillConfig:
    """The hard car configuration with few iterations and a coarse DP lattice."""
    cfg = load_config("hard")
    planner = replace(cfg.planner, iterations_first=600, iterations_later=120,
                      first_schedule=StepSchedule(hold=200, every=100),
                      later_schedule=StepSchedule(hold=40, every=40))
    experiment = replace(cfg.experiment, steps=4, dp_lattice=(60, 60, 9))
    return replace(cfg, name="tiny", planner=planner, experiment=experiment)
