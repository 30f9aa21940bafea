"""Is the behaviours-level PPO model faster than the reference controller at (10, 0.6)? Seeds 0-49 of
results/learning/compare.db (results/run_learning_compare.sh), paired by seed.

    .venv/bin/python results/learning/completion_times_d06.py

Prints, against each controller pair: on how many seeds the model's completion time is shorter, the geometric
mean of the per-seed ratio (controller / model), and a one-sided paired sign-flip permutation test of the mean log
ratio (20,000 flips, generator seed 0). A failed trial would count as an infinite time; at D = 0.6 none failed.
"""

import json
import sqlite3
from pathlib import Path

import numpy as np

DB = Path(__file__).parent / "compare.db"
MODEL = "models/ppo_behaviours_10x0.6.zip"
SEEDS = range(50)


def times(db: sqlite3.Connection, policy: str, match: dict) -> np.ndarray:
    """Completion time per seed (inf where the trial failed) of the rows whose params contain `match`."""
    by_seed = {}
    for params, seed, success, completion in db.execute(
            "SELECT params, seed, success, completion_time FROM trials WHERE policy = ? AND prey_distance = 0.6 "
            "AND status = 'ok'", (policy,)):
        if match.items() <= json.loads(params).items():
            by_seed[seed] = completion if success else np.inf
    return np.array([by_seed[s] for s in SEEDS])


def main() -> None:
    db = sqlite3.connect(DB)
    model = times(db, "policies.learned.from_file", {"path": MODEL})
    print(f"PPO behaviours: median {np.median(model):.1f} s over {len(model)} seeds")
    for pair in ((0.125, 0.004), (1.0, 0.5)):
        reference = times(db, "reference", {"p_explore_to_chain": pair[0], "p_chain_to_explore": pair[1]})
        log_ratio = np.log(reference) - np.log(model)
        rng = np.random.default_rng(0)
        flips = rng.choice([-1.0, 1.0], size=(20_000, len(log_ratio)))
        p = float(np.mean((flips * log_ratio).mean(axis=1) >= log_ratio.mean()))
        print(f"reference {pair}: median {np.median(reference):.1f} s; the model is faster on "
              f"{int(np.sum(model < reference))} of {len(model)} seeds; geometric mean ratio "
              f"{np.exp(log_ratio.mean()):.2f}; one-sided paired permutation p = {p:.4f}")


if __name__ == "__main__":
    main()
