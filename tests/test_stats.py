"""The intervals of ``ppc_flight.core.stats`` against scipy's, and exact at the ends."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from ppc_flight.core.stats import t_interval, wilson_interval


@pytest.mark.parametrize("n", [1, 2, 5, 6, 10, 12, 20, 21, 31, 100])
def test_wilson_interval_is_scipys_and_exactly_0_and_1_at_no_and_every_success(n):
    for successes in range(n + 1):
        ours = wilson_interval(successes, n, z=stats.norm.ppf(0.975))
        theirs = stats.binomtest(successes, n).proportion_ci(method="wilson")
        assert ours == pytest.approx([theirs.low, theirs.high], abs=1e-12)
        assert ours[0] <= successes / n <= ours[1]
    assert wilson_interval(0, n)[0] == 0.0
    assert wilson_interval(n, n)[1] == 1.0


def test_wilson_interval_of_no_episodes_is_none():
    assert wilson_interval(0, 0) is None


def test_t_interval_is_scipys():
    values = [4.2, 3.9, 4.4, 4.0, 4.1]
    mean, low, high = t_interval(values)
    theirs = stats.t.interval(0.95, len(values) - 1, loc=np.mean(values), scale=stats.sem(values))
    assert mean == pytest.approx(np.mean(values))
    assert (low, high) == pytest.approx(theirs)
    assert t_interval([1.0]) == (1.0, None, None)
