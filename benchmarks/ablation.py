"""What each change gives: the env with one optimisation at a time switched back to its plain reference, side by
side in interleaved blocks (N = 20, random actions, env.step only).

Variants: sensors = `observe_reference` (numpy) instead of the numba kernels; path = `analyse_chains_reference`;
physics = the public `pymunk.batch` + `Space.step` path instead of the direct cffi loop; actions = every agent's
action checked alone (`env._action_row`, the dict layer's diagnosis) instead of one `np.array`; and all four together
(close to the code before issue 7, which also had a numpy force computation and validating snapshots).
"""

from __future__ import annotations

import importlib
import time
from contextlib import ExitStack, contextmanager

import numpy as np

from benchmarks.common import RandomDriver, make_env, run_block, table
from chainenv import world
from chainenv.env import ChainEnv
from chainenv.path import analyse_chains_reference
from chainenv.sensors import observe_reference

env_module = importlib.import_module("chainenv.env")
N = 20
STEPS = 400
BLOCKS = 3


@contextmanager
def _patched(owner, name: str, value):
    original = getattr(owner, name)
    setattr(owner, name, value)
    try:
        yield
    finally:
        setattr(owner, name, original)


def _per_agent_actions(env: ChainEnv, actions: dict) -> np.ndarray:
    """The dict of actions stacked by checking every agent's alone (the dict layer does so only to name a culprit)."""
    return np.array([env_module._action_row(agent, actions[agent]) for agent in env.agents])


SWITCHES = {
    "sensors": lambda: _patched(env_module, "observe", observe_reference),
    "path": lambda: _patched(env_module, "analyse_chains", analyse_chains_reference),
    "physics": lambda: _patched(world._DirectBatch, "create", classmethod(lambda cls, *a: None)),
    "actions": lambda: _patched(ChainEnv, "_action_matrix", _per_agent_actions),
}
VARIANTS = {"all optimisations": (), **{f"reference {k}": (k,) for k in SWITCHES},
            "all four references": tuple(SWITCHES)}


def _runner(switches: tuple[str, ...]):
    with ExitStack() as stack:
        for s in switches:
            stack.enter_context(SWITCHES[s]())
        env = make_env(N)
        obs, _ = env.reset(seed=0)  # the world (and its physics path) is built here
    driver = RandomDriver(env)
    state = {"obs": obs}

    def block() -> float:
        with ExitStack() as stack:
            for s in switches:
                stack.enter_context(SWITCHES[s]())
            rate, state["obs"] = run_block(env, driver, state["obs"], STEPS)
        return rate.step_s

    return block


def run() -> str:
    runners = {name: _runner(switches) for name, switches in VARIANTS.items()}
    for block in runners.values():
        block()
    best = {name: float("inf") for name in runners}
    for _ in range(BLOCKS):
        for name, block in runners.items():
            best[name] = min(best[name], block())
    fastest = best["all optimisations"]
    rows = [[name, N * STEPS / s, s / STEPS * 1e6, s / fastest] for name, s in best.items()]
    return table(f"Ablation (N = {N}, random actions, env.step only, best of {BLOCKS} interleaved blocks of {STEPS})",
                 ["variant", "robot-steps/s", "us / step", "slowdown"], rows)


if __name__ == "__main__":
    t0 = time.perf_counter()
    print(run())
