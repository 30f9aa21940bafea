"""Diagnostic (issue 13): on a behaviours-level clone's own episode (env path, the clone sampling), how its holding
robots leave HOLD and how soon they come back, by what the robot was when it left (`policies.chain_flags`: a tail,
previous neighbour lost, folded, another member), with its hold memory (1 holding, 2 finished); and whether a
holding robot's LED changed without leaving HOLD (a colour re-picked by `BehaviourExecutor`, or its LED off).

    .venv/bin/python results/diagnostics/hold_switches.py MODEL --setup 10x2.4 --seed 0 --steps 8000
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

import chainenv
from evaluation.setups import parse_setup
from policies.behaviour_wrapper import Primitive
from policies.chain_flags import leave_tests, tail_test
from policies.learned import LearnedPolicy
from policies.protocol import default_policy_seed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("model")
    parser.add_argument("--setup", default="10x2.4")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=8000)
    args = parser.parse_args()
    setup = parse_setup(args.setup)
    env = chainenv.parallel_env(n_robots=setup.n_robots, prey_distance=setup.prey_distance)
    layout = env.layout
    observations, _ = env.reset(seed=args.seed)
    policy = LearnedPolicy.load(args.model, layout=layout, deterministic=False)
    policy.reset(env.possible_agents, seed=default_policy_seed(args.seed))
    counts: Counter = Counter()
    left: Counter = Counter()
    back: Counter = Counter()
    left_at: dict[int, tuple[int, str]] = {}
    before = follow_before = led_before = state_before = None
    for step in range(args.steps):
        obs = np.stack([observations[a] for a in env.possible_agents])
        actions = policy.act(observations)
        choices, follow = policy.choices.copy(), policy.followed
        led = np.argmax(np.stack([actions[a] for a in env.possible_agents])[:, 2:6], axis=1)
        if before is not None:
            held = before == Primitive.HOLD
            stays = held & (choices == Primitive.HOLD)
            counts["hold robot-steps"] += int(stays.sum())
            counts["colour re-picked in HOLD"] += int((stays & (follow != follow_before) & (led_before > 0)).sum())
            counts["LED off in HOLD"] += int((stays & (led == 0) & (led_before > 0)).sum())
            tail, tests = tail_test(obs, layout), leave_tests(obs, layout)
            for i in np.flatnonzero(held & (choices != Primitive.HOLD)).tolist():
                was = "tail" if tail[i] else "previous lost" if tests[i, 0] else "folded" if tests[i, 1] else "member"
                left[(Primitive(choices[i]).name, was, int(state_before[i]))] += 1
                left_at[i] = (step, was)
            for i in np.flatnonzero((choices == Primitive.HOLD) & ~held).tolist():
                if i in left_at:
                    start, was = left_at.pop(i)
                    back[(was, "within 1 s" if (step - start) * env.config.control_dt <= 1.0 else "later")] += 1
        before, follow_before, led_before, state_before = choices, follow, led, policy.hold_state
        observations, _, terminations, truncations, _ = env.step(actions)
        if any(terminations.values()) or any(truncations.values()):
            counts["episode ended at step"] = step
            break
    print(f"{args.model} at {setup.label}, seed {args.seed}, {args.steps} steps: {dict(counts)}")
    print("left HOLD (for, robot was, hold memory):", dict(left))
    print("back to HOLD (robot was, when):", dict(back))


if __name__ == "__main__":
    main()
