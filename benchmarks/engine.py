"""The compiled trial engine against today's env path, side by side (issue 12): `python -m benchmarks engine`.

1. Trials per core-hour at (N, D) = (10, 1.8) with the reference controller (0.125, 2^-8): the same eight trials
   (seeds 0-7, their first TRIAL_SECONDS) through `run_trial` (the env path) and `run_compiled`, CPU time of this
   process (`time.process_time`, so other people's load on the shared machine does not count), best of 3
   interleaved blocks. trials per core-hour = control steps per CPU second x 3600 / 83,334: every trial run to the
   10,000 s limit, a lower bound for both engines alike.
2. Both cores against one: the compiled block in one worker process alone, then in one per core at once (wall
   clock), two interleaved rounds, each with the load average before it and the share of a core each process got.
3. The whole Fig. 5 grid (121 pairs x 18 setups x 100 trials) from per-setup costs: each setup's CPU time per
   control step (COST_TRIALS trials of the paper-best pair, COST_SECONDS each) and per trial besides its steps
   (one-step trials); an upper bound with every trial to the 10,000 s limit, and an estimate with each pair's mean
   trial length from the race DB (`trial_lengths`; to the limit where it has none).
4. Memory: RSS over 1,000 batches (`run_compiled` calls of four short trials) after 50 warm-up batches, in a fresh
   interpreter (`benchmarks.memory`).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from benchmarks.common import table
from benchmarks.memory import _run_child, memory_row
from chainenv import ChainEnvConfig
from evaluation.engine import COMPILED_POLICY, PAIR as PAIR_NAMES, EngineTrial, run_compiled
from evaluation.policies import PolicySpec
from evaluation.setups import PAPER_SETUPS, PARAMETER_GRID, TIME_LIMIT, TRIALS, Setup, best_pair_stand_in
from evaluation.store import Store
from evaluation.trial import run_trial
from policies import PAPER_PAIR
from policies.protocol import steps_for

SETUP = Setup(10, 1.8)
PAIR = PAPER_PAIR
SEEDS = range(8)
TRIAL_SECONDS = 1000.0
COST_SECONDS = 500.0
COST_TRIALS = 8
CORE_ROUNDS = 2
RACE_DB = Path(__file__).resolve().parents[1] / "results" / "fig5_race_look" / "race.db"  # today's controller's
TRIAL_STEPS = steps_for(TIME_LIMIT, ChainEnvConfig().control_dt)  # 83,334
REPEATS = 3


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


def _wall_block(_: int) -> tuple[int, float, float]:
    """A compiled block of 16 trials: (control steps, wall seconds, CPU seconds of this process)."""
    cpu = time.process_time()
    steps, wall = _compiled_block(_compiled_trials(seeds=range(16)), time.perf_counter)
    return steps, wall, time.process_time() - cpu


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
    """One worker process alone, then one per core at once, in two interleaved rounds, with the load average and
    the share of a core each process got (its CPU time over its wall time: below 1 when others ran too)."""
    cores = os.cpu_count() or 1
    rows = []
    ratios = []
    with ProcessPoolExecutor(cores, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_wall_block, range(cores)))  # each worker loads the kernels
        for round_ in range(CORE_ROUNDS):
            load = os.getloadavg()[0]
            steps, wall, cpu = pool.submit(_wall_block, 0).result()
            single = steps / wall
            blocks = list(pool.map(_wall_block, range(cores)))
            together = sum(s for s, _, _ in blocks) / max(w for _, w, _ in blocks)
            shares = ", ".join(f"{c / w:.2f}" for _, w, c in blocks)
            ratios.append(together / single)
            rows.append([str(round_ + 1), f"{load:.2f}", f"{single:,.0f}", f"{cpu / wall:.2f}", f"{together:,.0f}",
                         shares, f"{together / single:.2f}"])
    load = os.getloadavg()
    return table(f"Compiled engine, one process against {cores} side by side (wall clock, 16 trials a process)",
                 ["round", "load average (1 min) before", "1 process: control steps / s", "its share of a core",
                  f"{cores} processes: control steps / s", "their shares of a core", "ratio"], rows) \
        + (f"\nLoad average after: {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} (1, 5, 15 min) on {cores} cores. The "
           "machine is shared: a ratio under the core count with shares under 1 says other processes took the "
           "cores, not that the engine does not scale (the processes share nothing).\n")


def _trial_overhead(n_robots: int) -> float:
    """CPU seconds a trial costs besides its control steps (validation, layout, streams, result), from one-step
    trials of N robots."""
    trials = [EngineTrial(Setup(n_robots, 1.2), seed, time_limit=ChainEnvConfig().control_dt) for seed in range(64)]
    steps, seconds = _compiled_block(trials)
    return seconds / len(trials)


def trial_lengths(path: Path = RACE_DB) -> dict[Setup, dict[tuple[float, float], list[int]]]:
    """Control steps of every stored compiled-engine trial of the reference controller with the 10,000 s limit,
    by setup and (P(e->c), P(c->e)) pair, from a results DB opened read-only (empty when it is missing)."""
    if not path.exists():
        return {}
    with Store(path, read_only=True) as store:
        rows = store.trials("status = 'ok' AND policy = ? AND time_limit = ? AND code_version LIKE ?",
                            (COMPILED_POLICY, TIME_LIMIT, "%engine-compiled%"))
    lengths: dict[Setup, dict[tuple[float, float], list[int]]] = {}
    for row in rows:
        params = json.loads(row["params"])
        if set(params) != set(PAIR_NAMES) or row["config"] != "{}":
            continue
        pair = (params[PAIR_NAMES[0]], params[PAIR_NAMES[1]])
        setup = Setup(row["n_robots"], row["prey_distance"])
        lengths.setdefault(setup, {}).setdefault(pair, []).append(row["steps"])
    return lengths


def _grid() -> str:
    """Per-setup cost of a control step and of a trial's fixed part, then the grid's upper bound (every trial to
    the limit) and an estimate from the trial lengths stored in the race DB (setups and pairs without stored
    trials: to the limit)."""
    overhead = {n: _trial_overhead(n) for n in sorted({s.n_robots for s in PAPER_SETUPS})}
    lengths = trial_lengths()
    rows = []
    bound = estimate = 0.0
    for setup in PAPER_SETUPS:
        trials = _compiled_trials(setup, best_pair_stand_in(setup), range(COST_TRIALS), COST_SECONDS)
        steps, seconds = _compiled_block(trials)
        per_step = max(seconds - len(trials) * overhead[setup.n_robots], 0.0) / steps
        trial_cost = per_step * TRIAL_STEPS + overhead[setup.n_robots]
        setup_bound = trial_cost * len(PARAMETER_GRID) * TRIALS / 3600
        stored = lengths.get(setup, {})
        mean_steps = [sum(stored[p]) / len(stored[p]) if p in stored else TRIAL_STEPS for p in PARAMETER_GRID]
        setup_estimate = sum(TRIALS * (m * per_step + overhead[setup.n_robots]) for m in mean_steps) / 3600
        bound += setup_bound
        estimate += setup_estimate
        n_stored = sum(len(v) for v in stored.values())
        source = (f"{n_stored:,} trials, {len(stored)} pairs; mean {sum(mean_steps) / len(mean_steps):,.0f} steps"
                  if stored else "none: every trial to the limit")
        rows.append([setup.label, f"{1e6 * per_step:.1f}", f"{1e3 * overhead[setup.n_robots]:.2f}",
                     f"{setup_bound:,.1f}", source, f"{setup_estimate:,.1f}"])
    rows.append(["all 18", "", "", f"{bound:,.1f}", "", f"{estimate:,.1f}"])
    with_data = [s.label for s in PAPER_SETUPS if s in lengths]
    return table(f"Estimated cost of the Fig. 5 grid on the compiled engine ({len(PARAMETER_GRID)} pairs x "
                 f"{len(PAPER_SETUPS)} setups x {TRIALS} trials), core-hours",
                 ["setup", "CPU us / control step", "CPU ms per trial besides its steps",
                  "upper bound (every trial to the limit)", "stored trial lengths (race DB)",
                  "estimate from the stored lengths"], rows) \
        + (f"\nCosts: {COST_TRIALS} trials of the setup's paper-best pair, their first {COST_SECONDS:g} s, CPU time; "
           "the fixed part from 64 one-step trials. The estimate takes each pair's mean trial length in "
           f"{_relative(RACE_DB)} (F-Race blocks of compiled-engine trials, seeds from 1000: {', '.join(with_data)}"
           " have stored trials) and, for a pair or setup with none stored, every trial to the limit; it assumes "
           "a pair's mean length over its stored seeds holds for 100 trials and that a step costs what it costs "
           "in the paper-best pair's trials. On this machine's 2 cores: upper bound "
           f"{bound / 2:,.1f} h, estimate {estimate / 2:,.1f} h of wall time.\n")


def _relative(path: Path) -> str:
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def _memory() -> str:
    engine = _run_child("engine")
    return table("Compiled engine memory (RSS, a fresh interpreter)", ["measure", "value", "detail"],
                 [memory_row(engine)])


def run() -> str:
    throughput, _ = _throughput()
    return "\n".join([throughput, _cores(), _grid(), _memory()])


if __name__ == "__main__":
    print(run())
