"""A learned policy's trial on the compiled engine against the controller's and against the env path, side by side
(issue 13): `python -m benchmarks learned`.

At (N, D) = (10, 1.8), CPU time of this process (`time.process_time`, so other people's load on the shared machine
counts less), best of REPEATS interleaved blocks: the shipped clone (`models/clone_behaviours_10x1.8.zip`,
sampled with the floor 0.002, as docs/learning.md evaluates it) on the compiled engine (COMPILED_SEEDS, their first
COMPILED_SECONDS, one batch) and on the env path (`run_trial`, ENV_SEEDS, their first ENV_SECONDS), and the
reference controller with the paper's pair on both (the same seeds and seconds as the clone's on each).
Cost per 10,000 s trial = CPU time per control step x 83,334 (every trial to the limit). The forward pass alone
(`policies.learned_kernels.forward` over the batch's robots, as the engine calls it) is timed beside them.
"""

from __future__ import annotations

import time
from pathlib import Path

import chainenv
from benchmarks.common import table
from benchmarks.engine import TRIAL_STEPS
from evaluation.engine import EngineTrial, run_compiled
from evaluation.learned_engine import LEARNED_POLICY, LearnedRunner, load
from evaluation.policies import PolicySpec
from evaluation.setups import Setup
from evaluation.trial import run_trial
from policies import PAPER_PAIR
from policies import learned_kernels as lk
from policies.learned import file_digest

SETUP = Setup(10, 1.8)
MODEL = Path(__file__).resolve().parents[1] / "models" / "clone_behaviours_10x1.8.zip"
COMPILED_SEEDS = range(16)
COMPILED_SECONDS = 1000.0
ENV_SEEDS = range(2)
ENV_SECONDS = 300.0
REPEATS = 3
FORWARD_CALLS = 200
INPUT_SECONDS = 200.0


def clone_spec() -> PolicySpec:
    return PolicySpec(LEARNED_POLICY, {"path": str(MODEL), "digest": file_digest(MODEL)[:19], "deterministic": 0,
                                       "min_probability": 0.002})


def _compiled_block(learned: PolicySpec | None) -> float:
    """CPU seconds per control step of the compiled engine over the seeds (the clone, or the controller)."""
    pair = {} if learned else dict(zip(("p_explore_to_chain", "p_chain_to_explore"), PAPER_PAIR))
    trials = [EngineTrial(SETUP, seed, time_limit=COMPILED_SECONDS, learned=learned, **pair)
              for seed in COMPILED_SEEDS]
    start = time.process_time()
    steps = sum(r.steps for r in run_compiled(trials))
    return (time.process_time() - start) / steps


def _env_block(spec: PolicySpec) -> float:
    """CPU seconds per control step of the env path over its seeds."""
    start = time.process_time()
    steps = sum(run_trial(spec, SETUP, seed, time_limit=ENV_SECONDS).steps for seed in ENV_SEEDS)
    return (time.process_time() - start) / steps


def _forward_per_env_step(spec: PolicySpec) -> float:
    """CPU seconds of one forward pass over every robot of a batch of len(COMPILED_SEEDS) envs, per env, on the
    inputs of the last step of their first INPUT_SECONDS (real observations: mostly zeros, which the first layer
    skips)."""
    network = load(spec)[1]
    runner = LearnedRunner(chainenv.make_config(n_robots=SETUP.n_robots, prey_distance=None), spec,
                           len(COMPILED_SEEDS), 1000)
    runner.run([(i, EngineTrial(SETUP, seed, time_limit=INPUT_SECONDS, learned=spec))
                for i, seed in enumerate(COMPILED_SEEDS)])
    inputs = runner.net[3]  # the rows of the trials' last step, all of them deciding at it
    rows = len(inputs)
    buffers = lk.new_buffers(network, rows)
    lk.forward(inputs, rows, network.weights, network.biases, network.layers, buffers)
    start = time.process_time()
    for _ in range(FORWARD_CALLS):
        lk.forward(inputs, rows, network.weights, network.biases, network.layers, buffers)
    return (time.process_time() - start) / FORWARD_CALLS / len(COMPILED_SEEDS)


def run() -> str:
    spec = clone_spec()
    for learned in (spec, None):  # compile (or load) the loops before timing
        run_compiled([EngineTrial(SETUP, 0, time_limit=1.0, learned=learned)])
    blocks: dict[str, list[float]] = {"clone, compiled": [], "reference, compiled": [], "clone, env": [],
                                      "reference, env": []}
    for _ in range(REPEATS):
        blocks["clone, compiled"].append(_compiled_block(spec))
        blocks["reference, compiled"].append(_compiled_block(None))
        blocks["clone, env"].append(_env_block(spec))
        blocks["reference, env"].append(_env_block(PolicySpec("reference")))
    best = {name: min(values) for name, values in blocks.items()}
    forward = _forward_per_env_step(spec)
    reference = best["reference, compiled"]
    rows = [[name, f"{1e6 * per_step:.1f}", f"{per_step * TRIAL_STEPS:,.1f}", f"{per_step / reference:.2f}",
             f"{per_step / best['clone, compiled']:.2f}"] for name, per_step in best.items()]
    rows.append(["  of which the clone's forward pass (compiled)", f"{1e6 * forward:.1f}",
                 f"{forward * TRIAL_STEPS:,.1f}", f"{forward / reference:.2f}", ""])
    return table(f"A learned policy's trial, (N, D) = {SETUP.n_robots, SETUP.prey_distance} (CPU time, best of "
                 f"{REPEATS} interleaved blocks)",
                 ["policy, engine", "CPU us / control step", "CPU s per 10,000 s trial (to the limit)",
                  "/ reference, compiled", "/ clone, compiled"], rows) \
        + (f"\nBlocks: compiled {len(COMPILED_SEEDS)} trials of {COMPILED_SECONDS:g} s in one batch; env path "
           f"{len(ENV_SEEDS)} trials of {ENV_SECONDS:g} s. The clone: {MODEL.name}, sampled, min_probability 0.002; "
           f"the reference: the paper's pair {PAPER_PAIR}. The forward pass: {FORWARD_CALLS} calls over "
           f"{len(COMPILED_SEEDS) * SETUP.n_robots} robots' inputs at {INPUT_SECONDS:g} s, per env.\n")


if __name__ == "__main__":
    print(run())
