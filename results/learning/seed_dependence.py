"""Does a seed make a trial easy or hard for every policy, or only for the one that ran it? For each setup, the
paper's-pair controller's successes per seed set, and every generalist's success on the seeds where the
controller succeeded and where it failed (all models' trials in results/learning/imitation/generalist_*/*.db
pooled; the controller's trials under the code digest that holds the most of them). Where the two rates agree,
the seed's arena (start positions) does not decide the outcome, pairing by seed removes no noise, and the
controller's count on one seed set is as much its own luck as the clones' counts are theirs (session 15). The
intervals are Wilson's, treating the pooled trials as independent; many models ran the same seeds, so where
seeds do matter they are too narrow.

    .venv/bin/python results/learning/seed_dependence.py > results/learning/seed_dependence.md
"""

from __future__ import annotations

import json
import sqlite3
from collections import Counter, defaultdict
from pathlib import Path

from evaluation.presets import reference
from evaluation.stats import wilson_interval
from policies import PAPER_PAIR

RUNS = Path(__file__).resolve().parent / "imitation"
SEED_SETS = ((0, 49), (50, 99), (100, 149))
PAPER = reference(PAPER_PAIR).params_json


def read() -> tuple[dict, dict]:
    """(controller: (N, D) -> seed -> success, clones: (N, D) -> [(seed, success)]) from every generalist DB."""
    controller: dict[tuple[int, float], dict[str, dict[int, int]]] = defaultdict(lambda: defaultdict(dict))
    clones: dict[tuple[int, float], dict[tuple[str, int], int]] = defaultdict(dict)
    for db in sorted(RUNS.glob("generalist_*/*.db")):
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as store:
            rows = store.execute("select policy, params, code_version, n_robots, prey_distance, seed, success "
                                 "from trials where status = 'ok'").fetchall()
        for policy, params, version, n, d, seed, success in rows:
            if policy == "reference" and params == PAPER:
                controller[n, d][version][seed] = int(success)
            elif policy != "reference":
                clones[n, d][json.loads(params)["path"], seed] = int(success)
    latest = {setup: max(by_version.values(), key=len) for setup, by_version in controller.items()}
    return latest, {setup: [(seed, s) for (_, seed), s in trials.items()] for setup, trials in clones.items()}


def main() -> None:
    controller, clones = read()
    print("# Seed dependence: clones' success where the paper's-pair controller succeeded and where it failed\n")
    print("`results/learning/seed_dependence.py`; every generalist's trials pooled (Wilson intervals as if "
          "independent).\n")
    print("| setup | controller, seeds " + " | ".join(f"{a}-{b}" for a, b in SEED_SETS) +
          " | clone trials | clones' success where the controller succeeded [95 % CI] | where it failed |")
    print("|---|" + "---|" * len(SEED_SETS) + "---|---|---|")
    for setup in sorted(controller, key=lambda s: (s[1], s[0])):
        mine = controller[setup]
        per_set = [f"{sum(mine[s] for s in range(a, b + 1) if s in mine)} / {sum(s in mine for s in range(a, b + 1))}"
                   for a, b in SEED_SETS]
        counts = Counter((mine[seed], s) for seed, s in clones.get(setup, []) if seed in mine)
        cells = []
        for outcome in (1, 0):
            n = counts[outcome, 0] + counts[outcome, 1]
            lo, hi = wilson_interval(counts[outcome, 1], n) if n else (float("nan"),) * 2
            cells.append(f"{counts[outcome, 1] / n:.2f} [{lo:.2f}, {hi:.2f}] of {n}" if n else "")
        print(f"| ({setup[0]}, {setup[1]:.1f}) | " + " | ".join(per_set) + f" | {sum(counts.values())} | "
              + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
