"""Shared helpers: drivers (random actions, the reference controller), timed blocks, table printing."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

import chainenv
from policies.paper_pair import PAPER_PAIR

REPEATS = 3  # timed blocks per measurement; the best block is reported


def make_env(n: int, prey_distance: float | None = 1.8, **fields) -> chainenv.ChainEnv:
    return chainenv.parallel_env(n_robots=n, prey_distance=prey_distance, max_cycles=10**9, **fields)


class RandomDriver:
    """Uniform random actions in [-1, 1]: a pool of 64 pre-drawn action dicts, cycled (drawing is not timed)."""

    name = "random"

    def __init__(self, env: chainenv.ChainEnv, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        agents = env.possible_agents
        self._pool = [dict(zip(agents, rng.uniform(-1, 1, (len(agents), 6)).astype(np.float32)))
                      for _ in range(64)]
        self._i = 0

    def reset(self, env: chainenv.ChainEnv, seed: int) -> None:
        self._i = 0

    def act(self, obs: dict) -> dict:
        self._i = (self._i + 1) % len(self._pool)
        return self._pool[self._i]


class ControllerDriver:
    """The reference controller, policies.ChainController, with the paper's best parameters."""

    name = "controller"

    def __init__(self, env: chainenv.ChainEnv, seed: int = 0) -> None:
        from policies import ChainController

        self.controller = ChainController(*PAPER_PAIR, layout=env.layout)

    def reset(self, env: chainenv.ChainEnv, seed: int) -> None:
        self.controller.reset(list(env.possible_agents), seed)

    def act(self, obs: dict) -> dict:
        return self.controller.act(obs)


DRIVERS = {"random": RandomDriver, "controller": ControllerDriver}


@dataclass
class Rate:
    """Seconds spent in env.step and in the driver's act over `steps` control steps of `n` robots."""

    n: int
    steps: int
    step_s: float
    act_s: float

    @property
    def total_s(self) -> float:
        return self.step_s + self.act_s

    @property
    def robot_steps_per_s(self) -> float:
        return self.n * self.steps / self.total_s

    @property
    def env_robot_steps_per_s(self) -> float:
        return self.n * self.steps / self.step_s

    @property
    def act_share(self) -> float:
        return self.act_s / self.total_s

    def real_time_factor(self, control_dt: float = 0.12) -> float:
        """Simulated seconds per wall-clock second."""
        return self.steps * control_dt / self.total_s


def run_block(env: chainenv.ChainEnv, driver, obs: dict, steps: int) -> tuple[Rate, dict]:
    """`steps` control steps, timing env.step and driver.act separately. Continues from `obs`."""
    step_s = act_s = 0.0
    clock = time.perf_counter
    for _ in range(steps):
        t0 = clock()
        actions = driver.act(obs)
        t1 = clock()
        obs, _, terminations, truncations, _ = env.step(actions)
        t2 = clock()
        act_s += t1 - t0
        step_s += t2 - t1
        if not env.agents:
            obs, _ = env.reset()
            driver.reset(env, 0)
    return Rate(env.config.n_robots, steps, step_s, act_s), obs


def best_of(blocks: Sequence[Rate]) -> Rate:
    return min(blocks, key=lambda r: r.total_s)


def measure(n: int, driver_name: str, steps: int, seed: int = 0, warmup: int = 50,
            repeats: int = REPEATS) -> Rate:
    env = make_env(n)
    driver = DRIVERS[driver_name](env, seed)
    obs, _ = env.reset(seed=seed)
    driver.reset(env, seed)
    _, obs = run_block(env, driver, obs, warmup)  # chains start to form; numba kernels are loaded
    blocks = []
    for _ in range(repeats):
        rate, obs = run_block(env, driver, obs, steps)
        blocks.append(rate)
    return best_of(blocks)


def timed_best(fn: Callable[[], None], repeats: int = REPEATS) -> float:
    """Best wall time of `repeats` calls of fn."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def table(title: str, header: Sequence[str], rows: Sequence[Sequence]) -> str:
    """A plain-text (Markdown) table."""
    cells = [[str(h) for h in header]] + [[c if isinstance(c, str) else _fmt(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = [f"### {title}", ""]
    for k, row in enumerate(cells):
        lines.append("| " + " | ".join(c.rjust(w) for c, w in zip(row, widths)) + " |")
        if k == 0:
            lines.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines) + "\n"


def _fmt(x) -> str:
    if isinstance(x, float):
        if abs(x) >= 100:
            return f"{x:,.0f}"
        if abs(x) >= 1:
            return f"{x:.2f}"
        return f"{x:.3f}"
    return f"{x:,}" if isinstance(x, int) else str(x)
