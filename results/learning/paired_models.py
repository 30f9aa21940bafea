"""Two learned models paired seed by seed on the setups and seeds both were compared on, each model's trials read
from its comparison DBs by its path: successes (exact McNemar), the paired difference with its 95 % interval, and
the median per-seed completion ratio (after / before) where both succeed, as `evaluation paired` writes them.
`reference` in a model's place is the controller with the paper's pair; `--margin PP` adds whether the interval's
lower end is above -PP points (non-inferiority at that margin, the issue's "within 10 points" with its uncertainty).

    .venv/bin/python results/learning/paired_models.py \\
        --before models/generalist_tiny_behaviours.zip results/learning/imitation/generalist_tiny/compare.db \\
        --after models/generalist_tiny_focus_behaviours.zip \\
        results/learning/imitation/generalist_tiny_focus/compare.db \\
        results/learning/imitation/generalist_tiny_focus/confirm.db
    .venv/bin/python results/learning/paired_models.py --margin 10 --before reference DB... --after MODEL DB...
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from evaluation.paired import PAIRED_FIELDS, comparison_cells, compare_runs
from evaluation.presets import reference
from evaluation.setups import Setup
from evaluation.store import Store
from policies import PAPER_PAIR

CONTROLLER = "reference"
"""The name that stands for the controller with the paper's pair in a model's place."""
PAPER_PARAMS = reference(PAPER_PAIR).params_json
"""Its stored params."""


def _is_run_of(model: str, row: dict) -> bool:
    """Whether a stored trial is `model`'s: the learned policy loaded from that path, or the paper's-pair controller."""
    if model == CONTROLLER:
        return row["policy"] == CONTROLLER and row["params"] == PAPER_PARAMS
    return json.loads(row["params"]).get("path") == model


def model_records(model: str, dbs: list[Path]) -> list[dict]:
    """The finished trials of the learned policy loaded from `model` (or of the paper's-pair controller) in `dbs`, as
    `compare_runs` records; a trial copied into several DBs counts once, and a seed stored twice with different
    outcomes or code (two specs of one model) is refused."""
    records: dict[tuple[str, int], dict] = {}
    for db in dbs:
        with Store(db, read_only=True) as store:
            for row in store.trials("status = 'ok'"):
                if not _is_run_of(model, row):
                    continue
                setup = Setup(row["n_robots"], row["prey_distance"]).label
                record = {"setup": setup, "seed": row["seed"], "code_version": row["code_version"],
                          **{k: row[k] for k in PAIRED_FIELDS}}
                if records.get((setup, row["seed"]), record) != record:
                    raise SystemExit(f"error: {model} has two different trials of {setup} seed {row['seed']} "
                                     f"(the second in {db})")
                records[setup, row["seed"]] = record
    if not records:
        raise SystemExit(f"error: no trials of {model} in {', '.join(map(str, dbs))}")
    return list(records.values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", nargs="+", required=True, metavar=("MODEL", "DB"), help="a model and its DBs")
    parser.add_argument("--after", nargs="+", required=True, metavar=("MODEL", "DB"), help="a model and its DBs")
    parser.add_argument("--margin", type=float, metavar="PP", help="add whether the difference's 95 %% interval "
                        "lies above -PP points")
    args = parser.parse_args()
    for name, values in (("--before", args.before), ("--after", args.after)):
        if len(values) < 2:
            parser.error(f"argument {name}: give a model (or {CONTROLLER}) and at least one DB")
        missing = [p for p in values[1:] if not Path(p).is_file()]
        if missing:
            parser.error(f"argument {name}: no DB at {', '.join(missing)}")
    if args.margin is not None and not args.margin > 0:
        parser.error(f"argument --margin: {args.margin} must be a positive number of points")
    before = model_records(args.before[0], [Path(p) for p in args.before[1:]])
    after = model_records(args.after[0], [Path(p) for p in args.after[1:]])
    print(f"# Paired: `{args.before[0]}` -> `{args.after[0]}`\n")
    margin = "" if args.margin is None else f" interval above -{args.margin:g} pp |"
    print("| setup | seeds | success before | success after | difference [95 % CI] | McNemar p | both succeed | "
          "completion after / before (median ratio) | permutation p |" + margin)
    print("|---|---|---|---|---|---|---|---|---|" + "---|" * bool(margin))
    rows = compare_runs(before, after)
    above = [args.margin is not None and 100 * row["difference_ci"][0] > -args.margin for row in rows]
    for row, is_above in zip(rows, above):
        print(f"| {row['setup']} | {comparison_cells(row)}" + (f" {'yes' if is_above else 'no'} |" if margin else ""))
    if margin:
        print(f"\nInterval above -{args.margin:g} pp on {sum(above)} of {len(rows)} setups.")


if __name__ == "__main__":
    main()
