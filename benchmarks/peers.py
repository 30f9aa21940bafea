"""Side by side in the same run, random actions, env.step only: our env (N = 10, and N = 20 for the issue's
target), MPE2's simple spread at N = 10 (the optional `bench` extra: `pip install mpe2`; `simple_spread_v4` in mpe2
1.2, `simple_spread_v3` before) and the naive baseline of our world at N = 10 (`benchmarks.naive`). Rates are per
agent-step.

Blocks of the three are interleaved and each rate is its best block, so the ratios compare like with like on a
shared machine."""

from __future__ import annotations

import importlib
import time
from types import ModuleType

import numpy as np

from benchmarks.common import RandomDriver, make_env, run_block, table
from benchmarks.naive import NaiveIrEnv

N = 10
STEPS = 800
BLOCKS = 3


MPE2_NAMES = ("simple_spread_v4", "simple_spread_v3")  # newest first


def mpe2_simple_spread() -> tuple[str, ModuleType | None, str]:
    """(name, module, '') for the first simple spread this mpe2 has, or ('', None, why there is none)."""
    try:
        import mpe2
    except ImportError as error:
        return "", None, f"mpe2 cannot be imported ({error}); `pip install mpe2`, the `bench` extra"
    for name in MPE2_NAMES:
        try:
            return name, importlib.import_module(f"mpe2.{name}"), ""
        except ModuleNotFoundError as error:
            if error.name != f"mpe2.{name}":  # the module exists but something it imports does not
                return "", None, f"mpe2.{name} cannot be imported: {error}"
        except ImportError as error:
            return "", None, f"mpe2.{name} cannot be imported: {error}"
    version = getattr(mpe2, "__version__", "of unknown version")
    return "", None, f"mpe2 {version} has none of {', '.join(MPE2_NAMES)}"


def _mpe2_runner(module: ModuleType):
    env = module.parallel_env(N=N, max_cycles=10**9)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = [{a: int(rng.integers(env.action_space(a).n)) for a in env.possible_agents} for _ in range(64)]

    def block() -> float:
        t0 = time.perf_counter()
        for k in range(STEPS):
            env.step(pool[k % 64])
        return (time.perf_counter() - t0) / N

    return block


def _chainenv_runner(env):
    n = env.config.n_robots
    driver = RandomDriver(env)
    state = {"obs": env.reset(seed=0)[0]}

    def block() -> float:
        rate, state["obs"] = run_block(env, driver, state["obs"], STEPS)
        return rate.step_s / n  # seconds per agent-step x STEPS

    return block


def run() -> str:
    runners = {"chainenv (this repo), N = 10": _chainenv_runner(make_env(N)),
               "chainenv (this repo), N = 20": _chainenv_runner(make_env(20)),
               "naive: our world, 1 segment query per IR ray, N = 10": _chainenv_runner(
                   NaiveIrEnv(n_robots=N, prey_distance=1.8, max_cycles=10**9))}
    name, module, why_not = mpe2_simple_spread()
    if module is not None:
        runners[f"MPE2 {name}, N = 10"] = _mpe2_runner(module)
    for block in runners.values():  # warm up
        block()
    best = {name: float("inf") for name in runners}
    for _ in range(BLOCKS):
        for name, block in runners.items():
            best[name] = min(best[name], block())
    ours10, ours20 = (STEPS / best[f"chainenv (this repo), N = {n}"] for n in (10, 20))
    rows = [[name, STEPS / s, ours10 / (STEPS / s), ours20 / (STEPS / s)] for name, s in best.items()]
    out = table(f"Peers side by side (random actions, env.step only, best of {BLOCKS} interleaved blocks of {STEPS} "
                "steps)", ["env", "agent-steps/s", "chainenv N=10 / this", "chainenv N=20 / this"], rows)
    if module is None:
        out += f"\nMPE2 skipped: {why_not}.\n"
    return out


if __name__ == "__main__":
    print(run())
