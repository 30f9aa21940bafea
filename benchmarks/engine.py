"""The compiled trial engine against today's env path, side by side (issue 12): `python -m benchmarks engine`.

1. Trials per core-hour at (N, D) = (10, 1.8) with the reference controller (0.125, 2^-8): the same eight trials
   (seeds 0-7, their first TRIAL_SECONDS) through `run_trial` (the env path) and `run_compiled`, CPU time of this
   process (`time.process_time`, so other people's load on the shared machine does not count), best of 3
   interleaved blocks. trials per core-hour = control steps per CPU second x 3600 / 83,334: every trial run to the
   10,000 s limit, a lower bound for both engines alike.
2. Both cores against one: the compiled block in one process, then in one process per core at once (wall clock).
3. The whole Fig. 5 grid (121 pairs x 18 setups x 100 trials) from per-setup costs: each setup's CPU time per
   control step (four trials of the paper-best pair, COST_SECONDS each) x 83,334 steps per trial, an upper bound
   (a trial that succeeds stops early).
4. Memory: RSS over 1,000 batches (`run_compiled` calls of four short trials) after 50 warm-up batches.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor

from benchmarks.common import table
from chainenv import ChainEnvConfig
from benchmarks.memory import _rss_mb
from evaluation.engine import EngineTrial, run_compiled
from evaluation.policies import PolicySpec
from evaluation.setups import PAPER_SETUPS, PARAMETER_GRID, TIME_LIMIT, TRIALS, Setup, best_pair_stand_in
from evaluation.trial import run_trial
from policies import PAPER_PAIR
from policies.protocol import steps_for

SETUP = Setup(10, 1.8)
PAIR = PAPER_PAIR
SEEDS = range(8)
TRIAL_SECONDS = 1000.0
COST_SECONDS = 500.0
TRIAL_STEPS = steps_for(TIME_LIMIT, ChainEnvConfig().control_dt)  # 83,334
REPEATS = 3
BATCHES = 1000


def _env_block() -> float:
    """Control steps per CPU second of the env path over the eight trials."""
    spec = PolicySpec("reference", {"p_explore_to_chain": PAIR[0], "p_chain_to_explore": PAIR[1]})
    start = time.process_time()
    steps = sum(run_trial(spec, SETUP, seed, time_limit=TRIAL_SECONDS).steps for seed in SEEDS)
    return steps / (time.process_time() - start)


def _compiled_trials(setup: Setup = SETUP, pair: tuple[float, float] = PAIR, seeds: range = SEEDS,
                     seconds: float = TRIAL_SECONDS) -> list[EngineTrial]:
    return [EngineTrial(setup, seed, *pair, time_limit=seconds) for seed in seeds]


def _compiled_block(trials: list[EngineTrial] | None = None, clock=time.process_time) -> tuple[int, float]:
    """(control steps, seconds on `clock`) of the compiled engine over `trials` (default: the eight)."""
    trials = trials or _compiled_trials()
    start = clock()
    steps = sum(r.steps for r in run_compiled(trials))
    return steps, clock() - start


def _wall_block(_: int) -> tuple[int, float]:
    """A compiled block of 16 trials timed on the wall clock (for the cores comparison)."""
    return _compiled_block(_compiled_trials(seeds=range(16)), time.perf_counter)


def _per_core_hour(steps_per_s: float) -> float:
    return steps_per_s * 3600 / TRIAL_STEPS


def _throughput() -> tuple[str, float]:
    run_compiled(_compiled_trials(seeds=range(1), seconds=1.0))  # load the compiled kernels
    env, compiled = [], []
    for _ in range(REPEATS):
        env.append(_env_block())
        steps, seconds = _compiled_block()
        compiled.append(steps / seconds)
    e, c = max(env), max(compiled)
    rows = [["env path (run_trial)", f"{1e6 / e:.1f}", f"{e:,.0f}", f"{_per_core_hour(e):,.0f}", "1.00"],
            ["compiled engine (run_compiled)", f"{1e6 / c:.1f}", f"{c:,.0f}", f"{_per_core_hour(c):,.0f}",
             f"{c / e:.1f}"]]
    return table(f"Trials per core-hour, (N, D) = {SETUP.n_robots, SETUP.prey_distance}, reference controller "
                 f"{PAIR[0]:g}, 2^-8 (CPU time, best of {REPEATS} interleaved blocks)",
                 ["engine", "CPU us / control step", "control steps / CPU s", "trials / core-hour (lower bound)",
                  "ratio"], rows), c / e


def _cores() -> str:
    cores = os.cpu_count() or 1
    single = max(s / t for s, t in (_wall_block(0) for _ in range(2)))
    with ProcessPoolExecutor(cores, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_wall_block, range(cores)))  # each worker loads the kernels
        blocks = list(pool.map(_wall_block, range(cores)))
    aggregate = sum(s for s, _ in blocks) / max(t for _, t in blocks)
    load = os.getloadavg()[0]
    return table("Compiled engine, one core against all (wall clock)",
                 ["processes", "control steps / s", "ratio"],
                 [["1", f"{single:,.0f}", "1.00"], [str(cores), f"{aggregate:,.0f}", f"{aggregate / single:.2f}"]]) \
        + (f"\nLoad average before this table: {load:.2f} on {cores} cores; the machine is shared, so the all-core "
           "figure counts whatever else ran at the time.\n")


def _grid() -> str:
    rows = []
    total = 0.0
    for setup in PAPER_SETUPS:
        steps, seconds = _compiled_block(_compiled_trials(setup, best_pair_stand_in(setup), range(4), COST_SECONDS))
        trial_hours = seconds / steps * TRIAL_STEPS / 3600
        cost = trial_hours * len(PARAMETER_GRID) * TRIALS
        total += cost
        rows.append([setup.label, f"{1e6 * seconds / steps:.1f}", f"{3600 * trial_hours:.2f}", f"{cost:,.1f}"])
    rows.append(["all 18", "", "", f"{total:,.1f}"])
    return table(f"Estimated cost of the Fig. 5 grid on the compiled engine ({len(PARAMETER_GRID)} pairs x "
                 f"{len(PAPER_SETUPS)} setups x {TRIALS} trials, every trial to the 10,000 s limit: an upper bound)",
                 ["setup", "CPU us / control step", "CPU s per 10,000 s trial", "core-hours"], rows) \
        + f"\nOn this machine's 2 cores: at most {total / 2:,.1f} h of wall time.\n"


def _memory() -> str:
    trials = _compiled_trials(seeds=range(4), seconds=6.0)
    for _ in range(50):
        run_compiled(trials)
    start = _rss_mb()
    for _ in range(BATCHES):
        run_compiled(trials)
    end = _rss_mb()
    return table("Compiled engine memory (RSS)", ["measure", "value", "detail"],
                 [[f"{BATCHES:,} batches of 4 trials (after 50 warm-up batches)", f"{end - start:+.2f} MB",
                   f"{start:.1f} -> {end:.1f} MB"]])


def run() -> str:
    throughput, _ = _throughput()
    return "\n".join([throughput, _cores(), _grid(), _memory()])


if __name__ == "__main__":
    print(run())
