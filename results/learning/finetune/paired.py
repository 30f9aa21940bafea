"""Paired comparisons of the policies in a `compare` DB, seed by seed (`evaluation.paired.compare_runs`): the exact
McNemar test and a paired-bootstrap interval on success, the median per-seed completion-time ratio where both
succeed with a sign-flip permutation p. A learned policy is named by the model file in its spec and its options other
than the path, digest and sampling (`min_probability=0.002`), the controller by its pair ('reference(2^-3, 2^-8)').

    python results/learning/finetune/paired.py results/learning/finetune/compare.db \
        --out results/learning/finetune/paired.md
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

from evaluation.paired import PAIRED_FIELDS, compare_runs, comparison_cells
from evaluation.store import Store
from policies.atomic import write_text_atomic

FIELDS = ("seed", *PAIRED_FIELDS)


def records_by_policy(db: Path) -> dict[str, list[dict]]:
    """The DB's finished trials as `compare_runs` records, per policy (named as the module docstring says)."""
    with Store(db, read_only=True) as store:
        rows = store.trials("status = 'ok'")
    runs: dict[str, list[dict]] = defaultdict(list)
    for row in rows:
        params = json.loads(row["params"])
        path = params.get("path")
        options = [f"{k}={v}" for k, v in sorted(params.items()) if k not in ("path", "digest", "deterministic")]
        if path:
            name = ", ".join([Path(path).stem, *options])
        else:
            pair = (params.get("p_explore_to_chain"), params.get("p_chain_to_explore"))
            name = f"{row['policy']}(" + ", ".join(f"2^{math.log2(p):g}" if p else "default" for p in pair) + ")"
        runs[name].append({"setup": f"{row['n_robots']}x{row['prey_distance']:g}", **{k: row[k] for k in FIELDS}})
    return dict(runs)


def markdown(db: Path) -> str:
    runs = records_by_policy(db)
    lines = ["| setup | before -> after | seeds | success before | after | difference [95 % CI] | McNemar p | "
             "both succeed | completion after / before (median ratio) | permutation p |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    names = sorted(runs, key=lambda n: (not n.startswith("reference"), n))
    for i, before in enumerate(names):
        for after in names[i + 1:]:
            lines += [f"| {r['setup']} | {before} -> {after} | {comparison_cells(r)}"
                      for r in compare_runs(runs[before], runs[after])]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("db", type=Path, help="a results DB of `python -m evaluation compare`")
    parser.add_argument("--out", type=Path, help="also write the Markdown table here")
    args = parser.parse_args(argv)
    if not args.db.is_file():
        parser.error(f"argument db: no results DB {args.db}")
    table = markdown(args.db)
    if args.out:
        write_text_atomic(args.out, table)
    print(table, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
