"""Pick one pair for a generalist to clone: the pair with the most successes over the 18 setups on the race's
seeds 1000-1009, the only instances every one of the 121 pairs ran (F-Race drops pairs after them), with each pair's
gain over the paper's pair per setup, and the setups where it did worse than the paper's pair (session 14's mixed
generalist keeps the paper's pair there). Chosen on the race's seeds, so the comparison's seeds 0-99 stay unseen.

    .venv/bin/python results/learning/pick_generalist_pair.py   # session 14: (2^-6, 2^-8), 151 of 180 against 145
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

from evaluation.stats import group_trials
from evaluation.store import Store
from policies.paper_pair import PAPER_PAIR

RACE_DB = Path(__file__).resolve().parents[1] / "fig5_race_look" / "race.db"
SHARED_SEEDS = range(1000, 1010)
SHOWN = 10


Table = dict[tuple[float, float], dict[tuple[int, float], int]]


def successes(db: Path = RACE_DB, seeds: range = SHARED_SEEDS) -> Table:
    """(P(e->c), P(c->e)) -> setup (N, D) -> the controller's successes on `seeds` in `db`; refuses a pair short of
    any seed or setup (pick_teacher_pair.py reads its screen with this too)."""
    with Store(db, read_only=True) as store:
        rows = store.trials("policy = 'reference' and seed between ? and ?", (seeds[0], seeds[-1]))
    table: dict = defaultdict(dict)
    for group in group_trials(rows):
        if group.n != len(seeds):
            raise SystemExit(f"error: {db}: pair {group.pair} has {group.n} of seeds {seeds[0]}-{seeds[-1]} at "
                             f"{group.setup.label}")
        table[group.pair][(group.setup.n_robots, group.setup.prey_distance)] = group.successes
    setups = {setup for by_setup in table.values() for setup in by_setup}
    for pair, by_setup in table.items():
        if len(by_setup) != len(setups):
            raise SystemExit(f"error: {db}: pair {pair} lacks some of the setups")
    return dict(table)


def ranked(table: Table) -> list[tuple[float, float]]:
    """The pairs, most successes over the 18 setups first."""
    return sorted(table, key=lambda pair: sum(table[pair].values()), reverse=True)


def picked_pair() -> tuple[float, float]:
    """The pair a generalist clones: the one with the most successes on the shared seeds."""
    return ranked(successes())[0]


def weaker_setups(table: Table, pair: tuple[float, float]) -> list[tuple[int, float]]:
    """The setups where `pair` had fewer successes than the paper's pair on the shared seeds."""
    return [setup for setup in sorted(table[pair]) if table[pair][setup] < table[PAPER_PAIR][setup]]


def power(p: float) -> str:
    return "1" if p == 1 else f"2^{round(math.log2(p))}"


def main() -> None:
    table = successes()
    setups = sorted(table[PAPER_PAIR])
    order = ranked(table)
    print(f"Successes of 10 on seeds 1000-1009 ({len(table)} pairs); per setup: gain over the paper's pair\n")
    print("| pair | total of 180 | " + " | ".join(f"({n}, {d})" for n, d in setups) + " |")
    print("|---" * (len(setups) + 2) + "|")
    for pair in order[:SHOWN] + ([PAPER_PAIR] if PAPER_PAIR not in order[:SHOWN] else []):
        gains = " | ".join(f"{table[pair][s] - table[PAPER_PAIR][s]:+d}" for s in setups)
        mark = " (paper)" if pair == PAPER_PAIR else ""
        print(f"| ({power(pair[0])}, {power(pair[1])}){mark} | {sum(table[pair].values())} | {gains} |")
    best = order[0]
    print(f"\npicked: {best[0]!r} {best[1]!r}")
    paper = f"{PAPER_PAIR[0]!r},{PAPER_PAIR[1]!r}"
    print("paper's pair where weaker, as --setup-pairs: "
          + " ".join(f"{n}x{d}={paper}" for n, d in weaker_setups(table, best)))


if __name__ == "__main__":
    main()
