"""Diagnostic (issue 13): where a clone's probability of leaving HOLD lies, on controller-driven episodes.

    .venv/bin/python results/diagnostics/hold_leaves.py MODEL --pair 0.0625 0.0078125 --setup 10x2.4 \
        --seeds 2000 2001 --time 2000

The controller (with `--pair`) drives; on every robot-step where it holds (its previous and its new label are
HOLD) the clone's probability of any other primitive is its chance of breaking the chain there, as the controller
never would. Printed per kind of holding robot (`policies.chain_flags`): finished (its HOLD began at the prey, the
controller's Finished), a tail (the controller's tail test: it may leave with P(c->e)), and a member with a
successor (never leaves); then the share of the members' leave mass on their likeliest rows.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from evaluation.setups import parse_setup
from policies.behaviour_wrapper import Primitive
from policies.chain_flags import FINISHED_HOLD, tail_test
from policies.learned import LearnedPolicy
from training.clone_data import record
from training.imitation import features


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("model")
    parser.add_argument("--pair", type=float, nargs=2, required=True, help="the driving controller's P(e->c) P(c->e)")
    parser.add_argument("--setup", default="10x2.4")
    parser.add_argument("--seeds", type=int, nargs="+", default=[2000, 2001])
    parser.add_argument("--time", type=float, default=2000.0)
    args = parser.parse_args()
    setup = parse_setup(args.setup)
    policy = LearnedPolicy.load(args.model)
    data = record(setup.n_robots, setup.prey_distance, args.seeds, args.time, pair=tuple(args.pair))
    with torch.no_grad():
        inputs = torch.as_tensor(features(data, policy.card, setup.n_robots))
        probs = policy.model.policy.get_distribution(inputs).distribution.probs.numpy()
    leave = 1.0 - probs[:, Primitive.HOLD]
    hold = (data.previous == Primitive.HOLD) & (data.primitives == Primitive.HOLD)
    finished = hold & (data.hold_state == FINISHED_HOLD)
    tail = hold & ~finished & tail_test(data.observations, policy.card.layout)
    member = hold & ~finished & ~tail
    print(f"{args.model} at {setup.label}, controller pair {tuple(args.pair)}, seeds {args.seeds}, {args.time:g} s")
    print("| holding robot | robot-steps | mean P(leave HOLD) | median | share of the leave mass |")
    print("|---|---|---|---|---|")
    for name, rows in (("finished", finished), ("tail", tail), ("member with a successor", member)):
        print(f"| {name} | {rows.sum():,} | {leave[rows].mean():.2e} | {np.median(leave[rows]):.2e} | "
              f"{leave[rows].sum() / leave[hold].sum():.0%} |")
    ordered = np.sort(leave[member])[::-1]
    for top in (0.001, 0.01):
        share = ordered[:int(top * len(ordered))].sum() / ordered.sum()
        print(f"members: the likeliest {top:.1%} of rows carry {share:.0%} of their leave mass")
    left = (data.previous == Primitive.HOLD) & (data.primitives != Primitive.HOLD)
    print(f"the controller left HOLD {left.sum()} times")


if __name__ == "__main__":
    main()
