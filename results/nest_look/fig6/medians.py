"""Fig. 6 medians per parameter set from a results DB of no-prey trials: exploration (with quartiles) at the last
sample and at 2,500 s, and the longest chain's reach and robots at the last sample.

    python results/nest_look/fig6/medians.py results/nest_look/fig6/fig6.db
"""

from __future__ import annotations

import json
import sqlite3
import sys

import numpy as np

QUERY = ("select t.params, s.time, s.exploration, s.chain_reach, s.chain_robots "
         "from samples s join trials t on t.id = s.trial_id")


def samples_by_set(path: str) -> dict[tuple[float, float], dict[float, list[tuple[float, float, float]]]]:
    """(P(e->c), P(c->e)) -> sample time -> [(exploration, chain reach, chain robots), one per trial]."""
    db = sqlite3.connect(f"file:{path}?immutable=1", uri=True)
    by_set: dict = {}
    for params, time, exploration, reach, robots in db.execute(QUERY):
        p = json.loads(params)
        key = (p["p_explore_to_chain"], p["p_chain_to_explore"])
        by_set.setdefault(key, {}).setdefault(time, []).append((exploration, reach, robots))
    return by_set


def main(path: str) -> None:
    for key, by_time in sorted(samples_by_set(path).items(), reverse=True):
        last_time = max(by_time)
        last = np.array(by_time[last_time])
        middle = np.array(by_time[min(by_time, key=lambda t: abs(t - 2500.0))])
        explored = 100 * last[:, 0]
        print(f"{key}: {len(last)} trials, at {last_time:g} s explored {np.median(explored):.0f} % "
              f"[{np.percentile(explored, 25):.0f}, {np.percentile(explored, 75):.0f}], at 2,500 s "
              f"{100 * np.median(middle[:, 0]):.0f} %; longest chain {np.median(last[:, 1]):.2f} m, "
              f"{np.median(last[:, 2]):.1f} robots")


if __name__ == "__main__":
    main(sys.argv[1])
