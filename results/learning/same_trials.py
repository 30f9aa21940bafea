"""Trial by trial, whether a comparison rerun under new code gave the same results as the stored run: every trial
stored in both DBs (the same policy, params, setup, seed, policy seed, time limit and config; the code version
may differ) is the same when its outcome fields (OUTCOME) are equal. For a change meant to keep every result, such
as a faster kernel that keeps the bits (docs/learning.md, "Session 17"):

    .venv/bin/python results/learning/same_trials.py BEFORE.db AFTER.db

Prints one line per policy (trials in both, the same, different) and the first differing trials; exits 1 when a
trial differs or no trial is in both.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from evaluation.store import Store

MATCH = ("policy", "params", "n_robots", "prey_distance", "seed", "policy_seed", "time_limit", "config")
"""The columns that name a trial whatever code ran it."""
OUTCOME = ("status", "success", "completion_time", "first_path_time", "path_robots", "steps", "sim_time",
           "tolerant_success", "tolerant_completion_time")
"""The columns a trial's result is judged the same by."""
SHOWN = 10
"""How many differing trials are printed."""


def by_trial(path: Path) -> dict[tuple[Any, ...], dict[str, Any]]:
    """A DB's trial rows by their MATCH columns."""
    with Store(path, read_only=True) as store:
        return {tuple(row[c] for c in MATCH): row for row in store.trials()}


def compare(before: Path, after: Path) -> tuple[dict[str, list[int]], list[str]]:
    """Per policy [in both, the same, different], and a line per differing trial."""
    old, new = by_trial(before), by_trial(after)
    counts: dict[str, list[int]] = {}
    differing: list[str] = []
    for trial in sorted(old.keys() & new.keys(), key=repr):
        tally = counts.setdefault(trial[0], [0, 0, 0])
        tally[0] += 1
        changed = [c for c in OUTCOME if old[trial][c] != new[trial][c]]
        tally[2 if changed else 1] += 1
        if changed:
            differing.append(f"{trial[0]} {trial[2]}x{trial[3]} seed {trial[4]}: "
                             + ", ".join(f"{c} {old[trial][c]!r} -> {new[trial][c]!r}" for c in changed))
    return counts, differing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before", type=Path, help="the stored run's results DB")
    parser.add_argument("after", type=Path, help="the rerun's results DB")
    args = parser.parse_args(argv)
    for name in ("before", "after"):
        if not getattr(args, name).is_file():
            parser.error(f"argument {name}: no results DB {getattr(args, name)}")
    counts, differing = compare(args.before, args.after)
    for policy, (both, same, different) in counts.items():
        print(f"{policy}: {both} trials in both, {same} the same, {different} different")
    for line in differing[:SHOWN]:
        print("  " + line)
    if not counts:
        print("no trial is in both DBs")
    return 1 if differing or not counts else 0


if __name__ == "__main__":
    sys.exit(main())
