"""Summaries of stored trials: success rates with Wilson intervals, medians with bootstrap intervals, rankings."""

from __future__ import annotations

import json
import math
from collections import defaultdict
from dataclasses import dataclass
from typing import Any

import numpy as np

from evaluation.setups import Setup

Z95 = 1.959963984540054
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0  # fixed, so that a report is the same every time it is made
PAIR_KEYS = ("p_explore_to_chain", "p_chain_to_explore")


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate; (0, 1) when there are no trials."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_median_interval(values: list[float], resamples: int = BOOTSTRAP_RESAMPLES,
                              seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the median; (nan, nan) without values."""
    if not values:
        return math.nan, math.nan
    data = np.asarray(values, dtype=float)
    draws = np.random.default_rng(seed).choice(data, size=(resamples, len(data)), replace=True)
    lo, hi = np.percentile(np.median(draws, axis=1), [2.5, 97.5])
    return float(lo), float(hi)


@dataclass(frozen=True)
class Group:
    """The finished trials of one (policy, parameters, setup, time limit)."""

    policy: str
    params: dict[str, Any]
    setup: Setup
    time_limit: float
    n: int
    successes: int
    completion_times: tuple[float, ...]  # of the successful trials
    tolerant_successes: int | None = None  # under the tolerant path test; None if a trial was not measured so

    @property
    def rate(self) -> float:
        return self.successes / self.n if self.n else math.nan

    @property
    def rate_interval(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.n)

    @property
    def median_completion(self) -> float:
        """Median completion time of the successful trials (nan if none succeeded)."""
        return float(np.median(self.completion_times)) if self.completion_times else math.nan

    @property
    def pair(self) -> tuple[float, float] | None:
        """(P(e->c), P(c->e)) if the policy is parametrised by them."""
        if all(k in self.params for k in PAIR_KEYS):
            return float(self.params[PAIR_KEYS[0]]), float(self.params[PAIR_KEYS[1]])
        return None

    @property
    def rank_key(self) -> tuple[float, float]:
        """Paper's order: higher success rate first, then lower median completion time."""
        median = self.median_completion
        return -self.rate, median if math.isfinite(median) else math.inf


def group_trials(rows: list[dict[str, Any]]) -> list[Group]:
    """Group 'ok' trial rows by policy, parameters, setup and time limit (failed cells are left out)."""
    buckets: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        if row["status"] == "ok":
            key = (row["policy"], row["params"], row["n_robots"], row["prey_distance"], row["time_limit"])
            buckets[key].append(row)
    groups = []
    for (policy, params, n_robots, d, limit), members in sorted(buckets.items(), key=lambda kv: _sort_key(kv[0])):
        times = tuple(float(r["completion_time"]) for r in members if r["success"])
        tolerant = [r.get("tolerant_success") for r in members]
        tolerant_successes = None if None in tolerant else sum(tolerant)
        groups.append(Group(policy, json.loads(params), Setup(n_robots, d), limit, len(members), len(times), times,
                            tolerant_successes))
    return groups


def _sort_key(key: tuple) -> tuple:
    policy, params, n, d, limit = key
    return policy, params, n, -1.0 if d is None else d, limit


def best_groups(groups: list[Group], setup: Setup, k: int = 3) -> list[Group]:
    """The k best parameter pairs for a setup, in the paper's order (success rate, then median completion time)."""
    candidates = [g for g in groups if g.setup == setup and g.pair is not None]
    return sorted(candidates, key=lambda g: (*g.rank_key, g.pair))[:k]


# --- racing (F-Race, Birattari et al. 2002): Friedman test on per-instance ranks, Conover's post-hoc -------------

def _regularised_gamma_q(a: float, x: float) -> float:
    """Q(a, x) = Gamma(a, x) / Gamma(a), by its series below a + 1 and its continued fraction above."""
    if x <= 0:
        return 1.0
    log_prefix = -x + a * math.log(x) - math.lgamma(a)
    if x < a + 1:
        term = total = 1.0 / a
        for n in range(1, 1000):
            term *= x / (a + n)
            total += term
            if abs(term) < abs(total) * 1e-15:
                break
        return max(0.0, 1.0 - total * math.exp(log_prefix))
    b, c, d = x + 1 - a, 1e300, 1.0 / (x + 1 - a)
    h = d
    for n in range(1, 1000):
        an = -n * (n - a)
        b += 2
        d = an * d + b
        d = 1e-300 if abs(d) < 1e-300 else d
        c = b + an / c
        c = 1e-300 if abs(c) < 1e-300 else c
        d = 1 / d
        h *= d * c
        if abs(d * c - 1) < 1e-15:
            break
    return math.exp(log_prefix) * h


def chi2_sf(x: float, df: int) -> float:
    """P(X >= x) for X chi-square with `df` degrees of freedom."""
    return _regularised_gamma_q(df / 2, x / 2)


def _regularised_beta(x: float, a: float, b: float) -> float:
    """I_x(a, b) by Lentz's continued fraction (on the side where it converges fast)."""
    if x <= 0:
        return 0.0
    if x >= 1:
        return 1.0
    if x > (a + 1) / (a + b + 2):
        return 1.0 - _regularised_beta(1 - x, b, a)
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log(1 - x)) / a
    f, c, d = 1.0, 1.0, 0.0
    for i in range(400):
        m = i // 2
        if i == 0:
            numerator = 1.0
        elif i % 2 == 0:
            numerator = m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
        else:
            numerator = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))
        d = 1 + numerator * d
        d = 1e-300 if abs(d) < 1e-300 else d
        d = 1 / d
        c = 1 + numerator / c
        c = 1e-300 if abs(c) < 1e-300 else c
        f *= c * d
        if abs(1 - c * d) < 1e-15:
            break
    return front * (f - 1)


def t_quantile(p: float, df: float) -> float:
    """The p-quantile (p > 0.5) of Student's t with `df` degrees of freedom, by bisection on its CDF."""
    def upper_tail(t: float) -> float:
        return 0.5 * _regularised_beta(df / (df + t * t), df / 2, 0.5)

    lo, hi = 0.0, 1e3
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if upper_tail(mid) > 1 - p else (lo, mid)
    return (lo + hi) / 2


def instance_ranks(costs: np.ndarray) -> np.ndarray:
    """(instances, candidates) costs -> ranks per instance, 1 = best, ties (failures: cost inf) share the mean rank."""
    ranks = np.empty_like(costs, dtype=float)
    for i, row in enumerate(costs):
        order = np.argsort(row, kind="stable")
        sorted_row = row[order]
        r = np.empty(len(row))
        start = 0
        while start < len(row):
            end = start
            while end + 1 < len(row) and sorted_row[end + 1] == sorted_row[start]:
                end += 1
            r[order[start:end + 1]] = (start + end) / 2 + 1
            start = end + 1
        ranks[i] = r
    return ranks


def friedman_survivors(costs: np.ndarray, alpha: float = 0.05) -> tuple[np.ndarray, float]:
    """F-Race's step: the Friedman test (with ties) on the ranks of `costs` (instances x candidates); if it rejects
    at `alpha`, Conover's post-hoc keeps the candidates not significantly worse than the best rank sum.
    Returns (boolean mask of survivors, Friedman p)."""
    n, k = costs.shape
    keep = np.ones(k, dtype=bool)
    if k < 2 or n < 2:
        return keep, 1.0
    ranks = instance_ranks(costs)
    sums = ranks.sum(axis=0)
    a = float(np.sum(ranks**2))
    c = n * k * (k + 1) ** 2 / 4
    if a - c <= 1e-12:  # every instance a complete tie
        return keep, 1.0
    t = (k - 1) * (float(np.sum(sums**2)) - n * c) / (a - c)  # Conover's T1, exact with ties
    p = chi2_sf(t, k - 1)
    if p >= alpha:
        return keep, p
    df = (n - 1) * (k - 1)
    spread = math.sqrt(max(0.0, 2 * n * (1 - t / (n * (k - 1))) * (a - c) / df))
    best = sums.min()
    return sums - best <= t_quantile(1 - alpha / 2, df) * spread, p


PERMUTATIONS = 10_000


def ks_statistic(a: np.ndarray, b: np.ndarray) -> float:
    """The two-sample Kolmogorov-Smirnov statistic: the largest gap between the two empirical distributions."""
    points = np.concatenate([a, b])
    cdf_a = np.searchsorted(np.sort(a), points, side="right") / len(a)
    cdf_b = np.searchsorted(np.sort(b), points, side="right") / len(b)
    return float(np.max(np.abs(cdf_a - cdf_b)))


def ks_permutation_test(a: list[float], b: list[float], permutations: int = PERMUTATIONS,
                        seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """Two-sample KS test by permutation: (statistic, p-value), p = share of relabellings with a statistic at
    least as large (the observed one counted, so p > 0). (nan, nan) when a sample is empty."""
    if not a or not b:
        return math.nan, math.nan
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    observed = ks_statistic(x, y)
    pooled = np.concatenate([x, y])
    rng = np.random.default_rng(seed)
    at_least = 1
    for _ in range(permutations):
        shuffled = rng.permutation(pooled)
        at_least += ks_statistic(shuffled[:len(x)], shuffled[len(x):]) >= observed - 1e-12
    return observed, at_least / (permutations + 1)
