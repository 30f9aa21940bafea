"""Training throughput: agent-steps per second of shared-policy PPO at both action levels, on the env path
(`ParallelVecEnv` over PettingZoo env copies) and on the compiled engine (`EngineVecEnv`) side by side, and how the
wall time splits between the env (the vec-env's step and reset) and the learner (policy forward passes and PPO
updates).

The same hyperparameters as `results/run_training.sh` (N = 10, D = 0.6, 8 env copies), a short run per level and
engine, one process, with one torch thread (the training default) and with torch's default of one per core, each
the fastest of two interleaved runs; the ratio column is the engine's rate over the env path's at the same level
and threads. Each engine is warmed up (one
reset and step, so numba's compilation or cache load is not timed). Needs the `train` extra.
"""

from __future__ import annotations

import os
import time

import numpy as np
import torch
from stable_baselines3.common.vec_env import VecEnvWrapper

from benchmarks.common import table
from evaluation.engine import ENGINES
from training.train_ppo import TrainConfig, make_model, make_vec_env

LEVELS = {  # action level -> (its run_training.sh options, agent-decisions timed)
    "wheels": (dict(gamma=0.999, n_steps=256), 2 * 8 * 10 * 256),
    "behaviours": (dict(decision_steps=8, gamma=0.99, ent_coef=0.01, n_steps=128), 2 * 8 * 10 * 128),
}
REPEATS = 2  # runs per engine, interleaved (env, compiled, env, compiled); the fastest is reported



class TimedVecEnv(VecEnvWrapper):
    """Adds up the wall time spent inside the wrapped vec-env's reset and step."""

    def __init__(self, venv) -> None:
        super().__init__(venv)
        self.seconds = 0.0

    def reset(self):
        start = time.perf_counter()
        obs = self.venv.reset()
        self.seconds += time.perf_counter() - start
        return obs

    def step_wait(self):
        start = time.perf_counter()
        result = self.venv.step_wait()
        self.seconds += time.perf_counter() - start
        return result


def measure(level: str, engine: str, threads: int) -> tuple[float, float, float]:
    """One run: (agent-decisions/s, robot control steps/s, env share of the learn() wall time)."""
    options, decisions = LEVELS[level]
    cfg = TrainConfig(robots=10, distance=(0.6,), action_level=level, reward="shaped", copies=8, batch_size=1024,
                      n_epochs=5, progress=False, torch_threads=threads, engine=engine, **options)
    torch.set_num_threads(cfg.torch_threads)
    venv = TimedVecEnv(make_vec_env(cfg, 0.6))
    venv.reset()
    venv.step(np.array([venv.action_space.sample() for _ in range(venv.num_envs)]))  # compile or load, untimed
    venv.seconds = 0.0
    model = make_model(cfg, venv)
    model.tensorboard_log = None
    start = time.perf_counter()
    model.learn(decisions)
    wall = time.perf_counter() - start
    done = model.num_timesteps
    venv.close()
    return done / wall, done * cfg.decision_steps / wall, venv.seconds / wall


def run() -> str:
    rows = []
    for level in LEVELS:
        for threads in dict.fromkeys((1, os.cpu_count() or 1)):
            runs = [(engine, measure(level, engine, threads)) for _ in range(REPEATS) for engine in ENGINES]
            rates = {engine: max(r for e, r in runs if e == engine) for engine in ENGINES}  # the fastest run
            for engine, (decisions, steps, env_share) in rates.items():
                rows.append([level, engine, threads, LEVELS[level][0].get("decision_steps", 1), decisions, steps,
                             f"{env_share:.0%}", f"{1 - env_share:.0%}", f"{decisions / rates['env'][0]:.2f}"])
    note = ("\nagent-decisions = SB3 timesteps (one per robot and decision); a behaviours decision is held for "
            "decision_steps control steps. env = ParallelVecEnv over pymunk env copies; compiled = EngineVecEnv "
            "(python -m training.train_ppo --engine compiled). learner = everything in learn() outside the env: "
            "forward passes while collecting, PPO's epochs, logging. ratio = agent-decisions/s over the env path's "
            "at the same level and threads; it cannot exceed 1 / the env path's learner share (the part of the "
            "time that no env removes). torch's default is one thread per core; one process alone gains little "
            "from it, and several processes side by side then oversubscribe the cores (see docs/learning.md).\n")
    return table("Training throughput, shared PPO, (N, D) = (10, 0.6), 8 copies",
                 ["action level", "engine", "torch threads", "control steps per decision", "agent-decisions/s",
                  "robot control steps/s", "env share", "learner share", "ratio"], rows) + note


if __name__ == "__main__":
    print(run())
