"""A learned policy's trial on the compiled engine against the controller's and against the env path, side by side
(issue 13): `python -m benchmarks learned`.

At (N, D) = (10, 1.8), CPU time of this process (`time.process_time`, so other people's load on the shared machine
counts less), best of REPEATS interleaved blocks: each of MODELS, sampled as docs/learning.md evaluates it, on the
compiled engine (COMPILED_SEEDS, their first COMPILED_SECONDS, one batch), the first (the shipped clone,
`models/clone_behaviours_10x1.8.zip`, two hidden layers of 256) also on the env path (`run_trial`, ENV_SEEDS, their
first ENV_SECONDS), and the reference controller with the paper's pair on both (the same seeds and seconds as the
clone's on each). MODELS' others are the models that meet issue 13's targets (docs/learning.md): the generalist
within 10 points on all 18 setups (two layers of 128) and its 64 x 64 twin, and the 128 x 128 generalist that meets
the (10, 1.8) and (10, 2.4) targets; with the clone they show what the network's size costs.
Cost per 10,000 s trial = CPU time per control step x 83,334 (every trial to the limit). Each model's forward pass
alone (`policies.learned_kernels.forward` over the batch's robots, as the engine calls it) is timed beside them.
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
MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
MODELS = {"clone": ("clone_behaviours_10x1.8.zip", {"min_probability": 0.002}),  # name: file, sampling options
          "generalist 128 x 128": ("generalist_small_teacher_total_behaviours.zip", {}),
          "generalist 64 x 64": ("generalist_tiny_teacher_total_behaviours.zip", {}),
          "pair generalist 128 x 128": ("experiments/generalist_small_pair_seed1_behaviours.zip", {})}
COMPILED_SEEDS = range(16)
COMPILED_SECONDS = 1000.0
ENV_SEEDS = range(2)
ENV_SECONDS = 300.0
REPEATS = 3
FORWARD_CALLS = 200
INPUT_SECONDS = 200.0


def model_spec(name: str) -> PolicySpec:
    """The spec of MODELS[name], sampled, as docs/learning.md evaluates it."""
    file, options = MODELS[name]
    path = MODELS_DIR / file
    return PolicySpec(LEARNED_POLICY, {"path": str(path), "digest": file_digest(path)[:19], "deterministic": 0,
                                       **options})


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
    specs = {name: model_spec(name) for name in MODELS}
    for learned in (*specs.values(), None):  # compile (or load) the loops before timing
        run_compiled([EngineTrial(SETUP, 0, time_limit=1.0, learned=learned)])
    clone = specs["clone"]
    blocks: dict[str, list[float]] = {f"{name}, compiled": [] for name in specs}
    blocks |= {"reference, compiled": [], "clone, env": [], "reference, env": []}
    for _ in range(REPEATS):
        for name, spec in specs.items():
            blocks[f"{name}, compiled"].append(_compiled_block(spec))
        blocks["reference, compiled"].append(_compiled_block(None))
        blocks["clone, env"].append(_env_block(clone))
        blocks["reference, env"].append(_env_block(PolicySpec("reference")))
    best = {name: min(values) for name, values in blocks.items()}
    reference = best["reference, compiled"]
    rows = [[name, f"{1e6 * per_step:.1f}", f"{per_step * TRIAL_STEPS:,.1f}", f"{per_step / reference:.2f}",
             f"{per_step / best['clone, compiled']:.2f}"] for name, per_step in best.items()]
    for name, spec in specs.items():
        forward = _forward_per_env_step(spec)
        rows.append([f"  of which the {name}'s forward pass (compiled)", f"{1e6 * forward:.1f}",
                     f"{forward * TRIAL_STEPS:,.1f}", f"{forward / reference:.2f}", ""])
    models = "; ".join(f"{name}: {file}, sampled" + "".join(f", {key} {value}" for key, value in options.items())
                       for name, (file, options) in MODELS.items())
    return table(f"A learned policy's trial, (N, D) = {SETUP.n_robots, SETUP.prey_distance} (CPU time, best of "
                 f"{REPEATS} interleaved blocks)",
                 ["policy, engine", "CPU us / control step", "CPU s per 10,000 s trial (to the limit)",
                  "/ reference, compiled", "/ clone, compiled"], rows) \
        + (f"\nBlocks: compiled {len(COMPILED_SEEDS)} trials of {COMPILED_SECONDS:g} s in one batch; env path "
           f"{len(ENV_SEEDS)} trials of {ENV_SECONDS:g} s. Models: {models}; "
           f"the reference: the paper's pair {PAPER_PAIR}. The forward pass: {FORWARD_CALLS} calls over "
           f"{len(COMPILED_SEEDS) * SETUP.n_robots} robots' inputs at {INPUT_SECONDS:g} s, per env.\n")

if __name__ == "__main__":
    print(run())
