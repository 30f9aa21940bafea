"""Two learned models paired seed by seed on the setups and seeds both were compared on, each model's trials read
from its comparison DBs by its path: successes (exact McNemar), the paired difference with its 95 % interval, and
the median per-seed completion ratio (after / before) where both succeed, as `evaluation paired` writes them.

    .venv/bin/python results/learning/paired_models.py \\
        --before models/generalist_tiny_behaviours.zip results/learning/imitation/generalist_tiny/compare.db \\
        --after models/generalist_tiny_focus_behaviours.zip \\
        results/learning/imitation/generalist_tiny_focus/compare.db \\
        results/learning/imitation/generalist_tiny_focus/confirm.db
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from evaluation.paired import PAIRED_FIELDS, comparison_cells, compare_runs
from evaluation.setups import Setup
from evaluation.store import Store


def model_records(model: str, dbs: list[Path]) -> list[dict]:
    """The finished trials of the learned policy loaded from `model` in `dbs`, as `compare_runs` records; refuses a
    seed stored twice (two specs of one model)."""
    records: dict[tuple[str, int], dict] = {}
    for db in dbs:
        with Store(db, read_only=True) as store:
            for row in store.trials("status = 'ok'"):
                if json.loads(row["params"]).get("path") != model:
                    continue
                setup = Setup(row["n_robots"], row["prey_distance"]).label
                if (setup, row["seed"]) in records:
                    raise SystemExit(f"error: {model} has two trials of {setup} seed {row['seed']} in {db}")
                records[setup, row["seed"]] = {"setup": setup, "seed": row["seed"],
                                               **{k: row[k] for k in PAIRED_FIELDS}}
    if not records:
        raise SystemExit(f"error: no trials of {model} in {', '.join(map(str, dbs))}")
    return list(records.values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", nargs="+", required=True, metavar=("MODEL", "DB"), help="a model and its DBs")
    parser.add_argument("--after", nargs="+", required=True, metavar=("MODEL", "DB"), help="a model and its DBs")
    args = parser.parse_args()
    for name, values in (("--before", args.before), ("--after", args.after)):
        if len(values) < 2:
            parser.error(f"argument {name}: give a model and at least one DB")
    before = model_records(args.before[0], [Path(p) for p in args.before[1:]])
    after = model_records(args.after[0], [Path(p) for p in args.after[1:]])
    print(f"# Paired: `{args.before[0]}` -> `{args.after[0]}`\n")
    print("| setup | seeds | success before | success after | difference [95 % CI] | McNemar p | both succeed | "
          "completion after / before (median ratio) | permutation p |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in compare_runs(before, after):
        print(f"| {row['setup']} | {comparison_cells(row)}")


if __name__ == "__main__":
    main()
