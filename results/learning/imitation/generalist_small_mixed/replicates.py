"""The mixed generalist's replicates (network seeds 0-2, and the 64 x 64 network) against the paper's-pair
controller on each seed set: successes of 50 per setup, the difference in points where it is 10 or more, and how
many of the 18 setups each model is within 10 points on (a difference of -10 or more; session 15).

    .venv/bin/python results/learning/imitation/generalist_small_mixed/replicates.py > \\
        results/learning/imitation/generalist_small_mixed/replicates.md
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

from evaluation.presets import reference
from policies import PAPER_PAIR

ROOT = Path(__file__).resolve().parents[4]
RUNS = ROOT / "results" / "learning" / "imitation"
MODELS = {"seed 0": ("models/generalist_small_mixed_behaviours.zip", "generalist_small_mixed"),
          "seed 1": ("models/experiments/generalist_small_mixed_seed1_behaviours.zip", "generalist_small_mixed_seed1"),
          "seed 2": ("models/experiments/generalist_small_mixed_seed2_behaviours.zip", "generalist_small_mixed_seed2"),
          "64 x 64": ("models/generalist_tiny_mixed_behaviours.zip", "generalist_tiny_mixed")}
SEED_SETS = {"0-49": "compare.db", "50-99": "confirm.db", "100-149": "fresh.db"}
PAPER = reference(PAPER_PAIR).params_json


def successes(db: Path, first: int, last: int, model: str | None) -> dict[tuple[int, float], dict[int, int]]:
    """(N, D) -> seed -> success of `model` (None: the paper's-pair controller) in `db` on seeds first-last."""
    found: dict[tuple[int, float], dict[int, int]] = {}
    if not db.is_file():
        return found
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as store:
        rows = store.execute("select policy, params, n_robots, prey_distance, seed, success from trials where "
                             "status = 'ok' and seed between ? and ?", (first, last)).fetchall()
    for policy, params, n, d, seed, success in rows:
        mine = (policy == "reference" and params == PAPER) if model is None else \
            (policy != "reference" and json.loads(params).get("path") == model)
        if mine:
            found.setdefault((n, d), {})[seed] = int(success)
    return found


def main() -> None:
    print("# The mixed generalist's replicates against the paper's-pair controller\n")
    print("Successes of 50; in brackets the paired difference in points where it is 10 or more; blank: not run.\n")
    for seeds, name in SEED_SETS.items():
        first, last = (int(s) for s in seeds.split("-"))
        controller = successes(RUNS / "generalist_small_mixed" / name, first, last, None)
        learned = {label: successes(RUNS / run / name, first, last, model)
                   for label, (model, run) in MODELS.items()}
        print(f"## Seeds {seeds}\n")
        print("| setup | controller | " + " | ".join(MODELS) + " |")
        print("|---|---|" + "---|" * len(MODELS))
        within, complete = dict.fromkeys(MODELS, 0), dict.fromkeys(MODELS, 0)
        for setup in sorted(controller, key=lambda s: (s[1], s[0])):
            cells = []
            for label in MODELS:
                mine = learned[label].get(setup, {})
                common = set(mine) & set(controller[setup])
                if len(common) != last - first + 1:
                    cells.append("")
                    continue
                diff = 100 * sum(mine[s] - controller[setup][s] for s in common) / len(common)
                within[label] += diff >= -10
                complete[label] += 1
                cells.append(f"{sum(mine.values())}" + (f" ({diff:+.0f})" if abs(diff) >= 10 else ""))
            print(f"| ({setup[0]}, {setup[1]:.1f}) | {sum(controller[setup].values())} | " + " | ".join(cells) + " |")
        counts = [f"{within[label]} of {len(controller)}" if complete[label] == len(controller) else ""
                  for label in MODELS]
        print("| **within 10 points** | | " + " | ".join(counts) + " |\n")


if __name__ == "__main__":
    main()
