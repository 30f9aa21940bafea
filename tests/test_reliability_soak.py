"""Long run (slow; `make soak` or RUN_SLOW=1): a 10,000 s trial at N = 20 with the reference controller keeps every
invariant (checked every 100 steps), its memory is flat after step 10,000, and run_trial repeats it exactly."""

from __future__ import annotations

import dataclasses
import gc
import math
import os
import time

import pytest

import chainenv
from evaluation import PolicySpec, Setup, run_trial
from evaluation.measures import ExplorationGrid
from evaluation.policies import make_policy
from evaluation.setups import fig6_instants
from evaluation.trial import TrialResult, _sample, _sample_steps, default_policy_seed
from test_reliability_fuzz import check_invariants

pytestmark = [pytest.mark.slow, pytest.mark.skipif(os.environ.get("RUN_SLOW") != "1",
                                                   reason="slow (several minutes): RUN_SLOW=1 or `make soak`")]

SPEC = PolicySpec("reference", {"p_explore_to_chain": 0.125, "p_chain_to_explore": 2.0**-8})
SETUP = Setup(20, None)  # no prey: nothing can end the trial early, so all 83,334 steps run
SEED = 0
TIME_LIMIT = 10_000.0
CHECK_EVERY = 100
RSS_FROM_STEP = 10_000
RSS_LIMIT_KB = 5 * 1024


def rss_kb() -> int:
    gc.collect()
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS:"))


def instrumented_trial(report: dict) -> TrialResult:
    """`run_trial`'s loop, with the invariants checked every CHECK_EVERY steps and RSS read along the way."""
    policy_seed = default_policy_seed(SEED)
    config = chainenv.make_config(n_robots=SETUP.n_robots, prey_distance=SETUP.prey_distance)
    config = config.replace(max_cycles=math.ceil(TIME_LIMIT / config.control_dt - 1e-9))
    env = chainenv.parallel_env(config)
    sample_steps = _sample_steps(fig6_instants(TIME_LIMIT), config.control_dt, TIME_LIMIT)
    policy = make_policy(SPEC, seed=policy_seed)
    observations, infos = env.reset(seed=SEED)
    policy.reset(list(env.possible_agents), policy_seed)
    grid = ExplorationGrid(config)
    samples, rewards, terminated, step = [], {}, False, 0
    while True:
        grid.update(env.world_state)
        if step in sample_steps:
            samples.append(_sample(sample_steps[step], grid, env, policy))
        if step % CHECK_EVERY == 0:
            check_invariants(env, observations, rewards)
            report["checks"] += 1
        if step == RSS_FROM_STEP:
            report["rss_at_10000_kb"] = rss_kb()
        if not env.agents:
            break
        observations, rewards, terminations, _, infos = env.step(policy.act(observations))
        terminated = any(terminations.values())
        step += 1
    check_invariants(env, observations, rewards)
    report["checks"] += 1
    report["rss_end_kb"] = rss_kb()
    info = infos[env.possible_agents[0]]
    return TrialResult(setup=SETUP, seed=SEED, policy_seed=policy_seed, time_limit=TIME_LIMIT, success=terminated,
                       completion_time=chainenv.reached(info["completion_time"]) if terminated else None,
                       first_path_time=chainenv.reached(info["first_path_time"]),
                       path_robots=chainenv.path_of(info["path_robots"]) if terminated else None,
                       steps=step, sim_time=round(step * config.control_dt, 9), samples=tuple(samples))


def test_ten_thousand_seconds_at_n20_keep_invariants_flat_memory_and_repeat_exactly():
    report = {"checks": 0}
    start = time.perf_counter()
    first = instrumented_trial(report)
    report["first_s"] = time.perf_counter() - start
    start = time.perf_counter()
    again = run_trial(SPEC, SETUP, SEED, time_limit=TIME_LIMIT, sample_times=fig6_instants(TIME_LIMIT))
    report["repeat_s"] = time.perf_counter() - start
    growth = report["rss_end_kb"] - report["rss_at_10000_kb"]
    print(f"\nsoak: {first.steps} steps, {report['checks']} invariant checks, RSS {report['rss_at_10000_kb']} kB "
          f"at step {RSS_FROM_STEP} -> {report['rss_end_kb']} kB at the end ({growth:+d} kB), "
          f"{report['first_s']:.0f} s instrumented + {report['repeat_s']:.0f} s repeat; "
          f"exploration {[round(s.exploration, 3) for s in first.samples]}")
    assert first.steps == 83_334 and not first.success
    assert report["checks"] == 83_334 // CHECK_EVERY + 2
    assert growth < RSS_LIMIT_KB, f"RSS grew {growth} kB after step {RSS_FROM_STEP}"
    assert dataclasses.replace(again, wall_time=0.0) == first
