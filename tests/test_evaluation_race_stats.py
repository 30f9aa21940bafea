"""The racing statistics: chi-square and t quantiles, ranks with ties, the Friedman test and its post-hoc."""

import numpy as np
import pytest

from evaluation.stats import chi2_sf, friedman_survivors, instance_ranks, t_quantile


def test_the_distributions_match_their_tables():
    assert chi2_sf(3.841458820694124, 1) == pytest.approx(0.05, abs=1e-12)
    assert chi2_sf(18.307038053275146, 10) == pytest.approx(0.05, abs=1e-12)
    assert chi2_sf(0.0, 3) == 1.0
    assert t_quantile(0.975, 10) == pytest.approx(2.228138851986274, abs=1e-9)
    assert t_quantile(0.975, 3) == pytest.approx(3.182446305284263, abs=1e-9)


def test_ranks_share_ties_and_failures_rank_last():
    costs = np.array([[10.0, np.inf, 5.0, np.inf]])
    assert instance_ranks(costs).tolist() == [[2.0, 3.5, 1.0, 3.5]]


def test_without_ties_the_statistic_is_the_textbook_friedman():
    rng = np.random.default_rng(0)
    costs = rng.random((12, 4))
    ranks = instance_ranks(costs)
    n, k = costs.shape
    textbook = 12 / (n * k * (k + 1)) * np.sum(ranks.sum(axis=0) ** 2) - 3 * n * (k + 1)
    _, p = friedman_survivors(costs)
    assert p == pytest.approx(chi2_sf(textbook, k - 1))


def test_a_clearly_worse_candidate_is_dropped_and_equal_ones_survive():
    rng = np.random.default_rng(1)
    good = rng.random((15, 2))
    bad = np.full((15, 1), np.inf)  # always fails
    keep, p = friedman_survivors(np.hstack([good, bad]))
    assert p < 0.05 and keep.tolist() == [True, True, False]
    keep, p = friedman_survivors(rng.random((15, 3)))
    assert keep.all()
    assert friedman_survivors(np.full((6, 3), np.inf))[0].all(), "all failing everywhere: nothing to tell apart"
