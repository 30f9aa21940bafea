"""How likely each model is to switch primitive, by the robot's previous primitive, on the same states: those of
the clone sampling its primitives on the compiled engine (4 envs of N = 10 for 6,000 control steps, every third
step kept; env seeds from 5000, which no training or evaluation run uses). A chain member whose model switches
away from HOLD breaks the chain; the controller's own leave probability is P(c->e) = 2^-8 = 0.0039 per step.

    python results/learning/finetune/switches.py models/clone_along_behaviours_10x1.8.zip \\
        models/experiments/finetune_behaviours_10x1.8_8000000.zip models/finetune_behaviours_10x1.8.zip
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO

import chainenv
from policies.behaviour_wrapper import Primitive
from training.engine_vec_env import EngineVecEnv
from training.vec_env import PreviousPrimitive

CLONE = Path("models/clone_along_behaviours_10x1.8.zip")


def clone_states(distance: float, steps: int = 6000, every: int = 3, seed: int = 5000) -> torch.Tensor:
    """The inputs the clone sees while it drives (sampling), every `every`-th control step."""
    clone = PPO.load(CLONE, device="cpu")
    torch.manual_seed(seed)  # the clone's sampled primitives (SB3 draws from torch's generator)
    venv = PreviousPrimitive(EngineVecEnv([chainenv.make_config(n_robots=10, prey_distance=distance)] * 4,
                                          "behaviours", 1, "controller", "along"))
    venv.seed(seed)
    obs, rows = venv.reset(), []
    for t in range(steps):
        if t % every == 0:
            rows.append(obs)
        obs = venv.step(clone.predict(obs, deterministic=False)[0])[0]
    return torch.as_tensor(np.concatenate(rows))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("models", nargs="+", type=Path, help="behaviours-level model zips with the previous primitive")
    parser.add_argument("--distance", type=float, default=1.8, help="nest-prey distance D of the states")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    inputs = clone_states(args.distance)
    previous = inputs[:, -len(Primitive):].numpy()
    previous = np.where(previous.any(axis=1), previous.argmax(axis=1), -1)
    print(f"{len(inputs)} states at D = {args.distance}; per previous primitive: rows, then per model the mean "
          "probability of switching to another primitive, the mean entropy (nats) and the mean probability of each "
          "primitive (" + ", ".join(p.name for p in Primitive) + ")")
    print("| previous | rows | " + " | ".join(f"{m.stem}" for m in args.models) + " |")
    print("|---|---|" + "---|" * len(args.models))
    probs = []
    for path in args.models:
        with torch.no_grad():
            probs.append(PPO.load(path, device="cpu").policy.get_distribution(inputs).distribution.probs.numpy())
    for p in Primitive:
        rows = previous == p
        if rows.sum() < 100:
            continue
        cells = [f"{1 - q[rows, p].mean():.4f}, {-(q[rows] * np.log(q[rows] + 1e-12)).sum(axis=1).mean():.3f}, "
                 f"({' '.join(f'{v:.4f}' for v in q[rows].mean(axis=0))})" for q in probs]
        print(f"| {p.name} | {rows.sum()} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
