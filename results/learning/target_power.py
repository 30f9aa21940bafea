"""How often issue 13's generalist target ("within 10 percentage points of the controller's success on every one of
the 18 setups", 50 seeds each) would be met by chance, by a policy exactly as good as the controller, or a little
better: each setup's success probability taken as the controller's observed rate, the two policies' 50 outcomes
independent (paired seeds make them a little correlated, which would raise these probabilities somewhat).

    .venv/bin/python results/learning/target_power.py results/learning/imitation/generalist_flags/compare.db
"""

from __future__ import annotations

import argparse
import math
import sqlite3

SEEDS = 50
MARGIN = 5  # "within 10 points" of 50 trials: at most 5 fewer successes
ADVANTAGES = (0.0, 0.05, 0.10)  # the learned policy's success probability above the controller's


def binomial(p: float) -> list[float]:
    return [math.comb(SEEDS, k) * p ** k * (1 - p) ** (SEEDS - k) for k in range(SEEDS + 1)]


def p_within(p: float, advantage: float) -> float:
    """P(learned successes >= controller successes - MARGIN), both binomial over SEEDS."""
    controller, learned = binomial(p), binomial(min(1.0, p + advantage))
    return sum(controller[i] * learned[j] for i in range(SEEDS + 1) for j in range(SEEDS + 1) if j - i >= -MARGIN)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("db", help="a compare DB holding the reference controller's trials on seeds 0-49")
    args = parser.parse_args()
    with sqlite3.connect(args.db) as db:
        rows = db.execute("select n_robots, prey_distance, sum(success), count(*) from trials where "
                          "policy = 'reference' and seed < ? group by 1, 2 order by 2, 1", (SEEDS,)).fetchall()
    if not rows or any(count != SEEDS for *_, count in rows):
        raise SystemExit(f"{args.db}: expected the reference controller's {SEEDS} trials on every setup")
    print("| setup | controller's successes of 50 | " + " | ".join(
        f"P(within 10 pp), learned {'+' + str(round(100 * a)) + ' pp' if a else 'as good'}" for a in ADVANTAGES)
        + " |")
    print("|---|---|" + "---|" * len(ADVANTAGES))
    totals = [1.0] * len(ADVANTAGES)
    for n, d, successes, _ in rows:
        chances = [p_within(successes / SEEDS, a) for a in ADVANTAGES]
        totals = [t * c for t, c in zip(totals, chances)]
        print(f"| ({n}, {d:.1f}) | {successes} | " + " | ".join(f"{c:.3f}" for c in chances) + " |")
    print("| **all 18** | | " + " | ".join(f"**{t:.2f}**" for t in totals) + " |")


if __name__ == "__main__":
    main()
