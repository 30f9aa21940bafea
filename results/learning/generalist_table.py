"""One line per setup for a generalist's comparison DB: the controller's successes with the paper's pair and with the
setup's confirmed best pair (where the DB has them), the generalist's, and the paired differences in points;
seeds FIRST-LAST (default 0-49). The intervals and tests are in the compare.md files beside the DB.

    .venv/bin/python results/learning/generalist_table.py results/learning/imitation/generalist_small/compare.db \\
        models/generalist_small_behaviours.zip
"""

from __future__ import annotations

import argparse
import json
import runpy
import sqlite3
from pathlib import Path

from evaluation.setups import parse_setup
from policies import PAPER_PAIR

BEST_PAIRS = Path(__file__).resolve().parents[1] / "fig5_race_look" / "best_pairs.py"


def best_pairs() -> dict[tuple[int, float], tuple[float, float]]:
    """(N, D) -> the setup's confirmed best pair (results/fig5_race_look/best_pairs.py)."""
    labelled = runpy.run_path(str(BEST_PAIRS))["best_pairs"]()
    return {(setup.n_robots, setup.prey_distance): pair
            for setup, pair in ((parse_setup(label), pair) for label, pair in labelled.items())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("db")
    parser.add_argument("model", help="the generalist's model path, as in its policy spec")
    parser.add_argument("--seeds", default="0-49", help="FIRST-LAST (default 0-49)")
    args = parser.parse_args()
    first, last = (int(s) for s in args.seeds.split("-"))
    with sqlite3.connect(args.db) as db:
        rows = db.execute("select policy, params, n_robots, prey_distance, seed, success from trials "
                          "where seed between ? and ? and status = 'ok'", (first, last)).fetchall()
    paper = dict(zip(("p_explore_to_chain", "p_chain_to_explore"), PAPER_PAIR))
    pairs = best_pairs()
    results: dict[tuple[str, int, float], dict[int, int]] = {}
    for policy, params, n, d, seed, success in rows:
        values = json.loads(params)
        if policy == "reference":
            pair = (values.get("p_explore_to_chain", paper["p_explore_to_chain"]),
                    values.get("p_chain_to_explore", paper["p_chain_to_explore"]))
            kind = "paper" if pair == PAPER_PAIR else "best" if pair == pairs.get((n, d)) else None
        else:
            kind = "learned" if values.get("path") == args.model else None
        if kind:
            results.setdefault((kind, n, d), {})[seed] = int(success)
    print("| setup | controller, the paper's pair | controller, the best pair | generalist | generalist - paper's pair "
          "(pp) | generalist - best pair (pp) |")
    print("|---|---|---|---|---|---|")
    for n, d in sorted({(n, d) for _, n, d in results}, key=lambda s: (s[1], s[0])):
        cells, diffs, learned = [], [], results.get(("learned", n, d), {})
        for kind in ("paper", "best"):
            found = results.get((kind, n, d), {})
            cells.append(str(sum(found.values())) if found else "")
            seeds = set(found) & set(learned)
            diffs.append(f"{100 * sum(learned[s] - found[s] for s in seeds) / len(seeds):+.0f}" if seeds else "")
        print(f"| ({n}, {d:.1f}) | {cells[0]} | {cells[1]} | {sum(learned.values()) if learned else ''} | "
              f"{diffs[0]} | {diffs[1]} |")


if __name__ == "__main__":
    main()
