"""Diagnostic (issue 11): how the reference controller's robots move between behaviours on the env, and where new
chains start. It reads the controller's memory before and after each step and, only to classify chain starts, the
true world; it changes neither.

    .venv/bin/python results/diagnostics/transitions.py --setup 10x2.4 --seeds 0 1 --time 3000 [--set key=value ...]

Prints per seed: transition counts (C->S split into "lost" previous neighbour and "folded"; E->C split into joins at
a prey in view, at a lone blue (the nest or a blue tail member), and at other tails), the share of robot-steps in
each behaviour, how many starts at a lone blue happened next to the nest while a first chain member (green, within
0.45 m of the nest) already existed and how each of those explorers had come to follow the nest (from search, back
from a chain it left, by taking the nest for the member after a yellow one, or by losing a green one), and the
distribution of nest-rooted chains (every 25 steps).
"""

from __future__ import annotations

import argparse
import collections

import numpy as np

import chainenv
from chainenv.layout import Led
from policies.controller import CHAIN, EXPLORE, ChainController
from policies.perception import RED, Perception
from policies.protocol import default_policy_seed

NAMES = "SECF"
NEAR_NEST = 0.45  # metres: a robot this near the nest centre is "at the nest"


def run(setup: str, seed: int, time: float, params: dict[str, float]) -> dict[str, object]:
    n, d = setup.split("x")
    env = chainenv.parallel_env(n_robots=int(n), prey_distance=float(d))
    world = env.unwrapped if hasattr(env, "unwrapped") else env
    obs, _ = env.reset(seed=seed)
    controller = ChainController(layout=env.layout, **params)
    controller.reset(list(env.possible_agents), default_policy_seed(seed))
    counts: collections.Counter = collections.Counter()
    occupancy: collections.Counter = collections.Counter()
    chains: collections.Counter = collections.Counter()
    origin = ["?"] * int(n)  # how each explorer came to follow what it follows
    for step in range(int(time / env.config.control_dt)):
        p = Perception.from_observations(np.stack([obs[a] for a in env.possible_agents]), env.layout)
        before, follow, homeward = (controller.behaviour.copy(), controller.follow.copy(),
                                     controller.homeward.copy())
        actions = controller.act(obs)
        after = controller.behaviour
        occupancy.update(NAMES[b] for b in after)
        for i in np.flatnonzero((after == EXPLORE) & (controller.follow == Led.BLUE) & ~controller.homeward):
            if before[i] == 0:
                origin[i] = "from search"
            elif before[i] == EXPLORE and follow[i] == Led.YELLOW:
                origin[i] = "took the nest for the member after a yellow one"
            elif before[i] == EXPLORE and follow[i] == Led.GREEN:
                origin[i] = "lost the green member it followed"
            elif before[i] == EXPLORE and homeward[i]:
                origin[i] = "back from a chain it left"
        for i in np.flatnonzero(before != after):
            kind = f"{NAMES[before[i]]}->{NAMES[after[i]]}"
            if before[i] == CHAIN and after[i] == 0:
                kind += " lost" if not p.sees(follow)[i] else " folded"
            if before[i] == EXPLORE and after[i] == CHAIN:
                lone_blue = follow[i] == Led.BLUE and p.chain_count[i] == 1
                kind += " prey" if p.seen[i, RED] else (" lone blue" if lone_blue else " tail")
                if lone_blue and not p.seen[i, RED]:
                    state = world.world_state
                    at_nest = np.hypot(*(state.positions - state.nest).T)
                    first = (state.leds == Led.GREEN) & (at_nest < NEAR_NEST)
                    first[i] = False
                    if at_nest[i] < NEAR_NEST and first.any():
                        counts[f"start at the nest while a first member existed: {origin[i]}"] += 1
                    elif at_nest[i] < NEAR_NEST:
                        counts["start at the nest, no first member"] += 1
            counts[kind] += 1
        obs, _, terminated, _, _ = env.step(actions)
        if step % 25 == 0:
            chains[world.chain_analysis.n_chains] += 1
        if any(terminated.values()):
            counts["success"] += 1
            break
    total = sum(occupancy.values())
    return {"seed": seed, "transitions": dict(sorted(counts.items())),
            "behaviour share %": {k: round(100 * occupancy[k] / total, 1) for k in NAMES},
            "nest-rooted chains (share of samples %)": {k: round(100 * v / sum(chains.values()))
                                                       for k, v in sorted(chains.items())}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--setup", default="10x2.4")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--time", type=float, default=3000.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="controller parameter")
    args = parser.parse_args()
    params = {k: float(v) for k, v in (item.split("=", 1) for item in args.set)}
    for seed in args.seeds:
        print(run(args.setup, seed, args.time, params), flush=True)


if __name__ == "__main__":
    main()
