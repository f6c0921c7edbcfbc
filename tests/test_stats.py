"""The intervals of ``ppc_flight.core.stats`` against scipy's, exact at the ends, and inside the
support of a bounded quantity."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy import stats

from ppc_flight.core.stats import (BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, bootstrap_interval,
                                   mean_interval, probability_of_improvement, t_interval,
                                   wilson_interval)

#: counts where the Wilson interval is neither at 0 nor at 1 (k successes of n)
COUNTS = [(7, 10), (3, 17), (1, 6), (12, 31), (5, 9), (50, 100)]

#: non-negative samples whose Student-t interval reaches below 0 (one large value among small)
SKEWED = [[0.0, 0.0, 0.0, 0.0, 100.0], [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 45.8],
          [2.0, 3.0, 1.0, 4.0, 2.0, 3.0, 250.0, 1.0, 2.0, 5.0]]


@pytest.mark.parametrize("n", [1, 2, 5, 6, 10, 12, 20, 21, 31, 100])
def test_wilson_interval_is_scipys_and_exactly_0_and_1_at_no_and_every_success(n):
    for successes in range(n + 1):
        ours = wilson_interval(successes, n, z=stats.norm.ppf(0.975))
        theirs = stats.binomtest(successes, n).proportion_ci(method="wilson")
        assert ours == pytest.approx([theirs.low, theirs.high], abs=1e-12)
        assert ours[0] <= successes / n <= ours[1]
    assert wilson_interval(0, n)[0] == 0.0
    assert wilson_interval(n, n)[1] == 1.0


@pytest.mark.parametrize("successes, n", COUNTS)
def test_wilson_interval_by_default_is_scipys_95_percent_wilson(successes, n):
    """The default quantile, not one passed in: a 90 % z (1.645) or a rounded one fails."""
    theirs = stats.binomtest(successes, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(successes, n) == pytest.approx([theirs.low, theirs.high], abs=1e-12)


def test_wilson_interval_of_no_episodes_is_none():
    assert wilson_interval(0, 0) is None


def test_t_interval_is_scipys():
    values = [4.2, 3.9, 4.4, 4.0, 4.1]
    mean, low, high = t_interval(values)
    theirs = stats.t.interval(0.95, len(values) - 1, loc=np.mean(values), scale=stats.sem(values))
    assert mean == pytest.approx(np.mean(values))
    assert (low, high) == pytest.approx(theirs)
    assert t_interval([1.0]) == (1.0, None, None)


def _scipy_bootstrap(values, seed=BOOTSTRAP_SEED):
    return stats.bootstrap((np.asarray(values),), np.mean, n_resamples=BOOTSTRAP_RESAMPLES,
                           method="percentile", confidence_level=0.95,
                           rng=np.random.default_rng(seed)).confidence_interval


@pytest.mark.parametrize("values", SKEWED)
def test_bounded_mean_interval_is_scipys_percentile_bootstrap_and_stays_above_0(values):
    mean, low, high = mean_interval(values, support=(0.0, None))
    theirs = _scipy_bootstrap(values)
    assert mean == np.mean(values) and (low, high) == (theirs.low, theirs.high)
    t_low = stats.t.interval(0.95, len(values) - 1, loc=np.mean(values),
                             scale=stats.sem(values))[0]
    assert t_low < 0.0 <= min(values) <= low < mean < high <= max(values)


def test_interval_of_a_share_stays_at_or_below_1():
    values = [1.0, 1.0, 1.0, 1.0, 0.2]
    t_high = stats.t.interval(0.95, 4, loc=np.mean(values), scale=stats.sem(values))[1]
    mean, low, high = mean_interval(values, support=(0.0, 1.0))
    assert (low, high) == tuple(_scipy_bootstrap(values))
    assert t_high > 1.0 >= high > mean > low >= 0.2


def test_unbounded_mean_interval_is_the_student_t_interval():
    values = SKEWED[0]
    mean, low, high = mean_interval(values)
    assert (low, high) == pytest.approx(stats.t.interval(0.95, len(values) - 1,
                                                         loc=np.mean(values),
                                                         scale=stats.sem(values)), abs=1e-12)
    assert low < 0.0 and mean_interval(values, support=(None, None)) == (mean, low, high)


def test_bootstrap_interval_is_reproducible_and_its_seed_is_the_resampling():
    values = SKEWED[2]
    assert bootstrap_interval(values) == bootstrap_interval(values)
    other = bootstrap_interval(values, seed=BOOTSTRAP_SEED + 1)
    assert other[1:] == tuple(_scipy_bootstrap(values, BOOTSTRAP_SEED + 1))
    assert other[1:] != bootstrap_interval(values)[1:]


@pytest.mark.parametrize("support", [(0.0, None), (None, None), (0.0, 1.0)])
def test_one_identical_or_no_value_gives_no_nan_and_no_warning(support):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert mean_interval([0.3] * 10, support) == pytest.approx((0.3, 0.3, 0.3), abs=1e-15)
        assert mean_interval([0.0, 0.0, 0.0], support) == (0.0, 0.0, 0.0)
        assert mean_interval([0.5], support) == (0.5, None, None)
        assert mean_interval([], support) == (None, None, None)
    mean, low, high = mean_interval([0.3] * 10, support)
    assert low <= mean <= high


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
