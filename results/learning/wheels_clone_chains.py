"""What the wheels-level clone's chains look like where it never forms a path (docs/learning.md, "Session 17"): a few
env-path episodes at (10, 1.2), the clone (its mean actions) against the paper's-pair controller on the same seeds,
read each control step from the env's own chain analysis and world state: how many robots show a colour, the share
of each colour among them, the longest nest-rooted chain and its reach.

    .venv/bin/python results/learning/wheels_clone_chains.py > results/learning/imitation/clone_wheels/chains.md
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import chainenv
from chainenv.layout import LED_NAMES
from policies.controller import ChainController
from policies.learned import LearnedPolicy
from policies.protocol import default_policy_seed, steps_for

MODEL = Path(__file__).resolve().parents[2] / "models" / "clone_wheels_10x1.8.zip"
N_ROBOTS, DISTANCE = 10, 1.2
SEEDS = range(3)
SECONDS = 600.0


def episode(name: str, seed: int) -> list[str]:
    """One episode's row: steps, mean robots lit, each colour's share of the lit, longest chain, its reach."""
    env = chainenv.parallel_env(n_robots=N_ROBOTS, prey_distance=DISTANCE)
    env.max_cycles = steps_for(SECONDS, env.config.control_dt)
    observations, _ = env.reset(seed=seed)
    policy = (LearnedPolicy.load(MODEL, layout=env.layout, deterministic=True) if name == "wheels clone"
              else ChainController(layout=env.layout))
    policy.reset(env.possible_agents, seed=default_policy_seed(seed))
    leds, longest, reach = [], 0, 0.0
    while env.agents:
        observations, _, terminations, truncations, _ = env.step(policy.act(observations))
        leds.append(env.world_state.leds.copy())
        analysis = env.chain_analysis
        longest, reach = max(longest, len(analysis.longest_chain)), max(reach, analysis.longest_chain_reach)
        if any(terminations.values()) or any(truncations.values()):
            break
    shown = np.array(leds)
    lit = shown[shown > 0]
    shares = " / ".join(f"{(lit == led).mean():.2f}" for led in range(1, len(LED_NAMES)))
    return [name, str(seed), str(len(shown)), f"{(shown > 0).sum(axis=1).mean():.1f}", shares, str(longest),
            f"{reach:.2f}"]


def main() -> None:
    colours = " / ".join(LED_NAMES[1:])
    print(f"# The wheels clone's chains at (N, D) = ({N_ROBOTS}, {DISTANCE}), env path, {SECONDS:g} s episodes\n")
    print(f"| policy | seed | control steps | robots lit (mean) | share of the lit: {colours} | longest chain | "
          "its reach (m) |")
    print("|---|---|---|---|---|---|---|")
    for name in ("wheels clone", "controller"):
        for seed in SEEDS:
            print("| " + " | ".join(episode(name, seed)) + " |")


if __name__ == "__main__":
    main()
