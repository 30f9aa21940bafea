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
            buckets[(row["policy"], row["params"], row["n_robots"], row["prey_distance"], row["time_limit"])].append(row)
    groups = []
    for (policy, params, n_robots, d, limit), members in sorted(buckets.items(), key=lambda kv: _sort_key(kv[0])):
        times = tuple(float(r["completion_time"]) for r in members if r["success"])
        groups.append(Group(policy, json.loads(params), Setup(n_robots, d), limit, len(members), len(times), times))
    return groups


def _sort_key(key: tuple) -> tuple:
    policy, params, n, d, limit = key
    return policy, params, n, -1.0 if d is None else d, limit


def best_groups(groups: list[Group], setup: Setup, k: int = 3) -> list[Group]:
    """The k best parameter pairs for a setup, in the paper's order (success rate, then median completion time)."""
    candidates = [g for g in groups if g.setup == setup and g.pair is not None]
    return sorted(candidates, key=lambda g: (*g.rank_key, g.pair))[:k]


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
