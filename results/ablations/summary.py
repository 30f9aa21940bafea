"""Paired summary of results/run_ablations.sh and run_nest_look.sh: each against the calibrated controller, same seeds.

    .venv/bin/python results/ablations/summary.py
"""

import sqlite3

import numpy as np

from evaluation.paired import mcnemar_exact, paired_difference_interval

ABLATIONS = (
    ("literal_join", "Explore -> Chain (ii) literal: join the moment the prey is in view (`prey_join_distance` = 0)"),
    ("finished_stays", "no Finished -> Search: a finished robot that lost its previous neighbour stays"),
    ("folded_stay", "folded members stay"),
    ("nest_look", "a reading, not a departure: an explorer that has just found the nest passes round it for 80 steps "
                  "before it may start a chain (`results/run_nest_look.sh`)"),
)


def load(name: str) -> dict[int, int]:
    db = sqlite3.connect(f"file:results/ablations/{name}.db?mode=ro", uri=True)
    return dict(db.execute("SELECT seed, success FROM trials WHERE status = 'ok'").fetchall())


def main() -> None:
    base = load("calibrated")
    print("| ablation | success | difference [95 % CI] | McNemar p |\n|---|---|---|---|")
    print(f"| none (the calibrated controller) | {sum(base.values())} / {len(base)} | | |")
    for name, label in ABLATIONS:
        other = load(name)
        seeds = sorted(set(base) & set(other))
        x = np.array([base[s] for s in seeds], float)
        y = np.array([other[s] for s in seeds], float)
        lo, hi = paired_difference_interval(x, y)
        p = mcnemar_exact(int(((x == 1) & (y == 0)).sum()), int(((x == 0) & (y == 1)).sum()))
        print(f"| {label} | {int(y.sum())} / {len(seeds)} | {100 * (y.mean() - x.mean()):+.0f} pp "
              f"[{100 * lo:+.0f}, {100 * hi:+.0f}] | {p:.3g} |")


if __name__ == "__main__":
    main()
