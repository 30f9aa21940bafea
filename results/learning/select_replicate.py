"""Choose which of a recipe's replicates to ship, on selection seeds of their own (200-249, which no comparison,
race or training run uses), before any comparison seed is run: the replicate within 10 points of the paper's-pair
controller on the most setups, then the one with the most successes, then the first named. Session 15 found a
recipe's replicates differ by up to 30 points, so a shipped model chosen on the comparison's seeds would be lucky.

    .venv/bin/python results/learning/select_replicate.py --db D1/select.db D2/select.db --models MODEL MODEL...
"""

from __future__ import annotations

import argparse
import runpy
from pathlib import Path

PAIRED_MODELS = runpy.run_path(str(Path(__file__).resolve().parent / "paired_models.py"))
CONTROLLER = PAIRED_MODELS["CONTROLLER"]
WITHIN = 10.0
"""Points below the controller a setup may be and still count as within."""


def outcomes(model: str, dbs: list[Path]) -> dict[tuple[str, int], bool]:
    """(setup label, seed) -> success of `model` (or the controller) in `dbs` (a trial copied into two counts once)."""
    return {(r["setup"], r["seed"]): bool(r["success"]) for r in PAIRED_MODELS["model_records"](model, dbs)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--db", nargs="+", required=True, type=Path, help="the selection seeds' DBs")
    parser.add_argument("--models", nargs="+", required=True, help="the replicates' model paths, in order")
    args = parser.parse_args()
    missing = [str(db) for db in args.db if not db.is_file()]
    if missing:
        parser.error(f"argument --db: no DB at {', '.join(missing)}")
    where = ", ".join(f"`{db}`" for db in args.db)
    control = outcomes(CONTROLLER, args.db)
    runs = [outcomes(model, args.db) for model in args.models]
    trials = set(runs[0])
    for model, run in zip(args.models, runs):
        if set(run) != trials or not trials <= set(control):
            raise SystemExit(f"error: {model} ran other seeds or setups than {args.models[0]} or the controller "
                             f"in {where}")
    setups = sorted({setup for setup, _ in trials}, key=lambda label: tuple(float(x) for x in label.split("x")))
    seeds = {setup: [seed for s, seed in trials if s == setup] for setup in setups}

    def wins(run: dict[tuple[str, int], bool], setup: str) -> int:
        return sum(run[setup, seed] for seed in seeds[setup])

    print(f"Successes on the seeds in {where} (difference with the controller in points)\n")
    print("| setup | controller | " + " | ".join(f"`{Path(m).name}`" for m in args.models) + " |")
    print("|---|---|" + "---|" * len(args.models))
    scores, columns = [], []
    for run in runs:
        points = {s: 100 * (wins(run, s) - wins(control, s)) / len(seeds[s]) for s in setups}
        scores.append((sum(points[s] >= -WITHIN for s in setups), sum(run.values())))
        columns.append([f"{wins(run, s)} ({points[s]:+.0f})" for s in setups])
    for i, setup in enumerate(setups):
        print(f"| {setup} | {wins(control, setup)} of {len(seeds[setup])} | "
              + " | ".join(column[i] for column in columns) + " |")
    print("\n| model | setups within 10 points | successes |\n|---|---|---|")
    for model, (within, total) in zip(args.models, scores):
        print(f"| `{model}` | {within} of {len(setups)} | {total} |")
    best = max(range(len(args.models)), key=lambda i: (scores[i], -i))
    print(f"\nselected: {args.models[best]}")


if __name__ == "__main__":
    main()
