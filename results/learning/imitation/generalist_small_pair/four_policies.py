"""Successes per setup of the four policies of session 14: the controller with the paper's pair and with the pair
the generalist copies (2^-6, 2^-8), and that generalist's two replicates (network seeds 0 and 1), on seeds LO-HI,
read from the replicates' comparison DBs beside this file.

    .venv/bin/python results/learning/imitation/generalist_small_pair/four_policies.py 0-49   # and 50-99
"""

from __future__ import annotations

import argparse
import runpy
import sqlite3
from pathlib import Path

from evaluation.presets import reference
from policies import PAPER_PAIR

HERE = Path(__file__).resolve().parent
SEED0_DBS = [HERE / "compare.db", HERE / "confirm.db"]
SEED1_DBS = [HERE.parent / "generalist_small_pair_seed1" / name for name in ("compare.db", "confirm.db")]


def controller(pair: tuple[float, float]) -> tuple[str, tuple[str, ...]]:
    """The trials of the reference controller with `pair` (P(e->c), P(c->e)), by their canonical params JSON."""
    return "policy = 'reference' and params = ?", (reference(pair).params_json,)


def policies() -> dict[str, tuple[list[Path], tuple[str, tuple[str, ...]]]]:
    """Column -> (DBs, which trials)."""
    picked = runpy.run_path(str(HERE.parents[1] / "pick_generalist_pair.py"))["picked_pair"]()
    return {"controller, the paper's pair": (SEED0_DBS, controller(PAPER_PAIR)),
            "controller, (2^-6, 2^-8)": (SEED0_DBS, controller(picked)),
            "its generalist clone, seed 0": (SEED0_DBS, ("policy != 'reference'", ())),
            "seed 1": (SEED1_DBS, ("policy != 'reference'", ()))}


def successes(dbs: list[Path], where: tuple[str, tuple[str, ...]], seeds: range) -> dict[tuple[int, float], list[int]]:
    """(N, D) -> outcomes of the matching trials, one per seed (a trial stored in both DBs counted once)."""
    outcomes: dict[tuple[tuple[int, float], int], int] = {}
    for db in dbs:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
            rows = connection.execute(f"select n_robots, prey_distance, seed, success from trials where status = 'ok' "
                                      f"and seed between ? and ? and {where[0]}", (seeds[0], seeds[-1], *where[1]))
            outcomes.update({((n, d), seed): success for n, d, seed, success in rows})
    by_setup: dict[tuple[int, float], list[int]] = {}
    for (setup, _), success in sorted(outcomes.items()):
        by_setup.setdefault(setup, []).append(success)
    return by_setup


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("seeds", help="LO-HI, e.g. 0-49")
    lo, hi = map(int, parser.parse_args().seeds.split("-"))
    columns = {name: successes(dbs, where, range(lo, hi + 1)) for name, (dbs, where) in policies().items()}
    print(f"Successes on seeds {lo}-{hi}\n")
    print("| setup | " + " | ".join(columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for n, d in sorted(columns["controller, the paper's pair"]):
        cells = [f"{sum(col.get((n, d), []))} / {len(col.get((n, d), []))}" for col in columns.values()]
        print(f"| ({n}, {d}) | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
