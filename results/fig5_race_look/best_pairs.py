"""Print each setup's confirmed best pair, rank 1 of the Fig. 5 order (success, then median completion; the
report's `evaluation.stats.best_groups`) over the race leaders' confirmation trials in confirm.db (seeds 2000-2099),
one line each: `NxD P(e->c) P(c->e)`; for scripts that compare against it (`best_pairs()` for Python ones).

    .venv/bin/python results/fig5_race_look/best_pairs.py
"""

from __future__ import annotations

from pathlib import Path

from evaluation.setups import PAPER_SETUPS
from evaluation.stats import best_groups, group_trials
from evaluation.store import Store

CONFIRM_DB = Path(__file__).resolve().parent / "confirm.db"


def best_pairs() -> dict[str, tuple[float, float]]:
    """Setup label (as the report writes it, e.g. "10x3") -> its rank-1 (P(e->c), P(c->e))."""
    with Store(CONFIRM_DB, read_only=True) as store:
        groups = group_trials([r for r in store.trials() if r["policy"] == "reference" and r["status"] == "ok"])
    return {setup.label: best[0].pair for setup in PAPER_SETUPS if (best := best_groups(groups, setup, 1))}


def main() -> None:
    for label, (pe, pc) in best_pairs().items():
        print(label, repr(pe), repr(pc))


if __name__ == "__main__":
    main()
