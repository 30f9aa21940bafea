"""Print each setup's confirmed best pair, rank 1 of the Fig. 5 table in confirm_report/summary.md (success, then
median completion, on seeds 2000-2099), one line each: `NxD P(e->c) P(c->e)`; for scripts that compare against it
(`best_pairs()` for Python ones).

    .venv/bin/python results/fig5_race_look/best_pairs.py
"""

from __future__ import annotations

import re
from pathlib import Path

SUMMARY = Path(__file__).resolve().parent / "confirm_report" / "summary.md"


def probability(cell: str) -> float:
    """'2^-7 (0.00781)' -> 2 ** -7; '1' -> 1.0."""
    power = re.match(r"2\^(-\d+)", cell)
    return 2.0 ** int(power.group(1)) if power else float(cell)


def best_pairs() -> dict[str, tuple[float, float]]:
    """Setup label (as the report writes it, e.g. "10x3") -> its rank-1 (P(e->c), P(c->e))."""
    pairs = {}
    for line in SUMMARY.read_text().splitlines():
        cells = [c.strip() for c in line.split("|")[1:-1]]
        if len(cells) == 8 and cells[1] == "1":  # setup, rank, P(e->c), P(c->e), success, ...
            pairs[cells[0]] = (probability(cells[2]), probability(cells[3]))
    return pairs


def main() -> None:
    for label, (pe, pc) in best_pairs().items():
        print(label, repr(pe), repr(pc))

if __name__ == "__main__":
    main()
