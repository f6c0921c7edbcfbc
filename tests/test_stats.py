"""The intervals of ``ppc_flight.core.stats`` against scipy's, and exact at the ends."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from ppc_flight.core.stats import probability_of_improvement, t_interval, wilson_interval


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


def test_probability_of_improvement_is_the_mann_whitney_statistic_averaged_over_tasks():
    rng = np.random.default_rng(4)
    tasks_x = [rng.normal(0.3, 1.0, 12), np.round(rng.normal(0.0, 1.0, 9), 1)]   # ties in task 2
    tasks_y = [rng.normal(0.0, 1.0, 15), np.round(rng.normal(0.0, 1.0, 11), 1)]
    u = [stats.mannwhitneyu(x, y).statistic / (len(x) * len(y)) for x, y in zip(tasks_x, tasks_y)]
    higher, lo, hi = probability_of_improvement(tasks_x, tasks_y, lower_is_better=False)
    assert higher == pytest.approx(np.mean(u), abs=1e-12) and lo <= higher <= hi
    lower = probability_of_improvement(tasks_x, tasks_y, lower_is_better=True)[0]
    assert lower == pytest.approx(1.0 - higher, abs=1e-12)      # the ties count one half each way
    # booleans (a rate): True is better; an empty task is left out
    p = probability_of_improvement([[True, True], [], [True]], [[True, False], [False], [False]],
                                   lower_is_better=False)
    assert p[0] == pytest.approx((0.75 + 1.0) / 2)
    assert probability_of_improvement([[]], [[1.0]], lower_is_better=True) is None


def test_probability_of_improvement_interval_covers_the_closed_form_value():
    """X ~ N(0.5, 1) against Y ~ N(0, 1): P(X > Y) = Phi(0.5 / sqrt 2) = 0.638."""
    rng = np.random.default_rng(11)
    truth = stats.norm.cdf(0.5 / np.sqrt(2.0))
    p, lo, hi = probability_of_improvement([rng.normal(0.5, 1.0, 300)], [rng.normal(0.0, 1.0, 300)],
                                           lower_is_better=False)
    assert lo < truth < hi and 0.02 < hi - lo < 0.12 and abs(p - truth) < 0.05
    x, y = [rng.normal(0.5, 1.0, 30)], [rng.normal(0.0, 1.0, 30)]
    again = probability_of_improvement(x, y, lower_is_better=False, seed=3)
    assert again == probability_of_improvement(x, y, lower_is_better=False, seed=3)
    assert again[1:] != probability_of_improvement(x, y, lower_is_better=False, seed=4)[1:]
