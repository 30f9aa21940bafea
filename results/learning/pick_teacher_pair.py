"""Pick the pair a generalist clones from the controller's screen on seeds 4000-4049 (`results/run_imitation.sh
teacher-screen`), by a rule fixed before the screen ran: a candidate qualifies when it is within 10 points (5 of 50)
of the paper's pair on every one of the 18 setups; the qualifier with the most successes over the 18 is picked; if
none qualifies, the candidate whose worst setup is least below the paper's pair (then the most successes).

Why: the generalist target is "within 10 points of the paper's-pair controller on every setup"; a clone is no
better than its teacher where paths are hard, so its teacher should give up nothing beyond that anywhere and gain
where it can. The comparison's seeds 0-149 and the selection seeds 200-249 play no part.

    .venv/bin/python results/learning/pick_teacher_pair.py   # the table, "picked: P(e->c) P(c->e)" and the pair
                                                             # with the most successes (session 16's second teacher)
"""

from __future__ import annotations

import math
import runpy
from pathlib import Path

from policies.paper_pair import PAPER_PAIR

SCREEN_DB = Path(__file__).resolve().parent / "imitation" / "teacher_screen" / "screen.db"
SCREEN_SEEDS = range(4000, 4050)
RACE_READER = runpy.run_path(str(Path(__file__).resolve().parent / "pick_generalist_pair.py"))
"""pick_generalist_pair.py, whose `successes` reads the controller's successes per pair and setup from a DB."""
MARGIN = 5
"""Successes of 50 (10 points) a qualifying candidate may lose to the paper's pair on a setup."""

Table = dict[tuple[float, float], dict[tuple[int, float], int]]


def successes(db: Path = SCREEN_DB) -> Table:
    """(P(e->c), P(c->e)) -> setup (N, D) -> successes of 50; refuses a pair short of a seed or a setup."""
    if not db.is_file():
        raise SystemExit(f"error: no screen DB at {db} (run results/run_imitation.sh teacher-screen)")
    table = RACE_READER["successes"](db, SCREEN_SEEDS)
    if PAPER_PAIR not in table or len(table[PAPER_PAIR]) != 18:
        raise SystemExit(f"error: {db}: the paper's pair lacks some of the 18 setups")
    return table


def worst_loss(table: Table, pair: tuple[float, float]) -> int:
    """The most successes `pair` loses to the paper's pair on any one setup (negative: it gains everywhere)."""
    return max(table[PAPER_PAIR][s] - table[pair][s] for s in table[PAPER_PAIR])


def picked_pair(table: Table) -> tuple[float, float]:
    """The rule of the module docstring, over every screened pair but the paper's."""
    candidates = [pair for pair in table if pair != PAPER_PAIR]
    qualified = [pair for pair in candidates if worst_loss(table, pair) <= MARGIN]
    if qualified:
        return max(qualified, key=lambda pair: (sum(table[pair].values()), pair))
    return min(candidates, key=lambda pair: (worst_loss(table, pair), -sum(table[pair].values()), pair))


def most_successes(table: Table) -> tuple[float, float]:
    """The screened pair with the most successes over the 18 setups (added after the screen: see docs/learning.md,
    Session 16, for why a second teacher was trained)."""
    return max(table, key=lambda pair: (sum(table[pair].values()), pair))


def power(p: float) -> str:
    return "1" if p == 1 else f"2^{round(math.log2(p))}"


def main() -> None:
    table = successes()
    setups = sorted(table[PAPER_PAIR])
    print(f"Successes of 50 on seeds {SCREEN_SEEDS[0]}-{SCREEN_SEEDS[-1]}: the paper's pair, then each candidate's "
          "gain over it per setup\n")
    print("| pair | total of 900 | worst loss | " + " | ".join(f"({n}, {d})" for n, d in setups) + " |")
    print("|---" * (len(setups) + 3) + "|")
    paper = " | ".join(str(table[PAPER_PAIR][s]) for s in setups)
    print(f"| ({power(PAPER_PAIR[0])}, {power(PAPER_PAIR[1])}) (paper) | {sum(table[PAPER_PAIR].values())} | - | "
          f"{paper} |")
    for pair in sorted(table, key=lambda p: -sum(table[p].values())):
        if pair != PAPER_PAIR:
            gains = " | ".join(f"{table[pair][s] - table[PAPER_PAIR][s]:+d}" for s in setups)
            print(f"| ({power(pair[0])}, {power(pair[1])}) | {sum(table[pair].values())} | "
                  f"{worst_loss(table, pair)} | {gains} |")
    best = picked_pair(table)
    print(f"\nQualify (worst loss <= {MARGIN} of 50): "
          + (", ".join(f"({power(p[0])}, {power(p[1])})" for p in table
                       if p != PAPER_PAIR and worst_loss(table, p) <= MARGIN) or "none"))
    print(f"picked: {best[0]!r} {best[1]!r}")
    total = most_successes(table)
    print(f"most successes: {total[0]!r} {total[1]!r}")


if __name__ == "__main__":
    main()
