"""Paired before/after comparison of two runs on the same (setup, seed) trials: what every controller change reports.

Success: the two rates, their difference with a 95 % paired-bootstrap interval over seeds, and the exact McNemar
test (two-sided binomial test on the discordant seeds). Completion time: on the seeds where both succeeded, the
median of the per-seed log ratio and a two-sided paired sign-flip permutation test of its mean.
Each run is a `failures.jsonl` of `python -m evaluation failures` (one record per trial) or a results DB holding one
policy per setup (a sweep of one controller version).
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from evaluation.failure_report import read_records
from evaluation.setups import Setup
from evaluation.stats import BOOTSTRAP_SEED
from evaluation.store import Store

RESAMPLES = 20_000  # bootstrap draws and sign flips: more than a report's medians need, for p-values near 0.05


def mcnemar_exact(only_before: int, only_after: int) -> float:
    """Two-sided exact McNemar p: the binomial(b + c, 1/2) probability of a split at least as uneven."""
    n = only_before + only_after
    if n == 0:
        return 1.0
    k = min(only_before, only_after)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2 * tail)


def paired_difference_interval(before: np.ndarray, after: np.ndarray) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of mean(after) - mean(before), resampling seeds (pairs kept together)."""
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    picks = rng.integers(0, len(before), size=(RESAMPLES, len(before)))
    diffs = after[picks].mean(axis=1) - before[picks].mean(axis=1)
    lo, hi = np.percentile(diffs, [2.5, 97.5])
    return float(lo), float(hi)


def sign_flip_p(differences: np.ndarray) -> float:
    """Two-sided paired permutation p of mean(differences) = 0, by random sign flips."""
    if len(differences) == 0:
        return 1.0
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    flips = rng.choice([-1.0, 1.0], size=(RESAMPLES, len(differences)))
    observed = abs(differences.mean())
    return float(np.mean(np.abs((flips * differences).mean(axis=1)) >= observed - 1e-12))


PAIRED_FIELDS = ("success", "completion_time", "tolerant_success", "tolerant_completion_time")
"""A trial's outcomes that a paired comparison reads, besides its setup and seed."""


def compare_runs(before: list[dict], after: list[dict], name: str = "success") -> list[dict]:
    """Per setup, the paired comparison over the seeds both runs hold. `name` is the outcome field: 'success' or
    'tolerant_success' (with 'completion_time' or 'tolerant_completion_time' as its time)."""
    time_field = "completion_time" if name == "success" else "tolerant_completion_time"
    by_setup: dict[str, dict[int, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for which, records in enumerate((before, after)):
        for r in records:
            by_setup[r["setup"]][r["seed"]].append((which, r))
    rows = []
    for setup, seeds in sorted(by_setup.items()):
        pairs = {s: dict(v) for s, v in seeds.items() if {w for w, _ in v} == {0, 1}}
        if not pairs:
            continue
        ordered = sorted(pairs)
        if any(name not in pairs[s][w] for s in ordered for w in (0, 1)):
            continue
        x = np.array([bool(pairs[s][0][name]) for s in ordered], dtype=float)
        y = np.array([bool(pairs[s][1][name]) for s in ordered], dtype=float)
        both = [s for s in ordered if pairs[s][0][name] and pairs[s][1][name]]
        log_ratio = np.array([math.log(pairs[s][1][time_field] / pairs[s][0][time_field]) for s in both
                              if pairs[s][0][time_field] > 0 and pairs[s][1][time_field] > 0])
        rows.append({"setup": setup, "seeds": len(ordered), "before": int(x.sum()), "after": int(y.sum()),
                     "difference_ci": paired_difference_interval(x, y),
                     "mcnemar_p": mcnemar_exact(int(np.sum((x == 1) & (y == 0))), int(np.sum((x == 0) & (y == 1)))),
                     "both": len(log_ratio),
                     "time_ratio": float(math.exp(np.median(log_ratio))) if len(log_ratio) else math.nan,
                     "time_p": sign_flip_p(log_ratio)})
    return rows


def db_records(path: Path) -> list[dict]:
    """A results DB's finished trials as comparison records; refuses a DB with two policies, parameter sets or code
    versions in one setup (their seeds would pair with themselves)."""
    with Store(path, read_only=True) as store:
        rows = store.trials("status = 'ok'")
    runs: dict[str, set[tuple]] = defaultdict(set)
    records = []
    for row in rows:
        setup = Setup(row["n_robots"], row["prey_distance"]).label
        runs[setup].add((row["policy"], row["params"], row["code_version"], row["time_limit"]))
        records.append({"setup": setup, "seed": row["seed"], **{k: row[k] for k in PAIRED_FIELDS}})
    mixed = sorted(s for s, r in runs.items() if len(r) > 1)
    if mixed:
        raise ValueError(f"{path} holds more than one policy, parameter set, code version or time limit in setup(s) "
                         f"{', '.join(mixed)}; compare DBs of one run each")
    return records


def run_records(path: Path) -> list[dict]:
    """The records of a failures file (.jsonl) or a results DB (.db)."""
    return db_records(path) if path.suffix == ".db" else read_records(path)


def markdown(before: Path, after: Path) -> str:
    """The comparison of two runs (failures files or results DBs) as a Markdown table, strict and tolerant."""
    a, b = run_records(before), run_records(after)
    lines = [f"# Paired comparison: `{before}` -> `{after}`", "",
             "| path test | setup | seeds | success before | success after | difference [95 % CI] | McNemar p | "
             "both succeed | completion after / before (median ratio) | permutation p |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, label in (("success", "strict"), ("tolerant_success", "tolerant")):
        lines += [f"| {label} | {r['setup']} | {comparison_cells(r)}" for r in compare_runs(a, b, name)]
    return "\n".join(lines) + "\n"


def comparison_cells(r: dict) -> str:
    """One `compare_runs` row's cells from its seed count on, as a Markdown row's tail: seeds, successes before and
    after, the difference with its interval, McNemar p, seeds both succeed, the completion ratio and its p."""
    lo, hi = r["difference_ci"]
    diff = (r["after"] - r["before"]) / r["seeds"]
    return (f"{r['seeds']} | {r['before']} | {r['after']} | {100 * diff:+.0f} pp [{100 * lo:+.0f}, {100 * hi:+.0f}] | "
            f"{r['mcnemar_p']:.3f} | {r['both']} | {r['time_ratio']:.2f} | {r['time_p']:.3f} |")
