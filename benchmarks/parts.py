"""Per-part timing of one env step, with the reference controller driving (N = 10 and 20, D = 1.8).

Each part is timed by wrapping the function the env calls (a perf_counter pair per call, well under 1 us):
physics = `World.step` (12 pymunk sub-steps); IR = `kernels.ir_activations`; camera = `kernels.select_blobs`
(the K nearest visible blobs per colour); observation assembly = the rest of `sensors.observe` (noise draw,
numpy's arctan2 of the selected blobs, `kernels.assemble_observation`); path test = `analyse_chains`; env glue =
the rest of `env.step` (action checks, snapshot, reward, info dicts); controller = `ChainController.act`.
The numpy reference column times the plain numpy definitions (`observe_reference`, `analyse_chains_reference`,
`ir_distances`, `camera_blobs`) on the same states, for comparison.
"""

from __future__ import annotations

import importlib
import time
from collections import defaultdict

import numpy as np

from benchmarks.common import ControllerDriver, make_env, table
from chainenv import kernels, sensors
from chainenv.path import analyse_chains_reference
from chainenv.world import World

env_module = importlib.import_module("chainenv.env")  # the module (chainenv.env is also a function)
STEPS = 800
WARMUP = 200


class _Timers:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self._undo: list = []

    def wrap(self, owner, name: str, label: str) -> None:
        original = getattr(owner, name)
        seconds = self.seconds

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                seconds[label] += time.perf_counter() - t0

        setattr(owner, name, timed)
        self._undo.append((owner, name, original))

    def restore(self) -> None:
        for owner, name, original in reversed(self._undo):
            setattr(owner, name, original)
        self._undo.clear()


def _parts(n: int) -> list[list]:
    env = make_env(n)
    driver = ControllerDriver(env)
    obs, _ = env.reset(seed=1)
    driver.reset(env, 1)
    for _ in range(WARMUP):
        obs, *_ = env.step(driver.act(obs))
    timers = _Timers()
    timers.wrap(World, "step", "physics")
    timers.wrap(kernels, "ir_activations", "ir")
    timers.wrap(kernels, "select_blobs", "camera")
    timers.wrap(env_module, "observe", "observe")
    timers.wrap(env_module, "analyse_chains", "path")
    states = []
    step_s = act_s = 0.0
    try:
        for k in range(STEPS):
            t0 = time.perf_counter()
            actions = driver.act(obs)
            t1 = time.perf_counter()
            obs, *_ = env.step(actions)
            t2 = time.perf_counter()
            act_s += t1 - t0
            step_s += t2 - t1
            if k % 8 == 0:
                states.append(env.world_state)
    finally:
        timers.restore()
    s = timers.seconds
    per = {"physics (World.step: 12 pymunk sub-steps)": s["physics"],
           "IR (ir_activations)": s["ir"],
           "camera (select_blobs)": s["camera"],
           "observation assembly (noise, arctan2, assemble)": s["observe"] - s["ir"] - s["camera"],
           "= observe, all of it (IR + camera + assembly)": s["observe"],
           "path test (analyse_chains)": s["path"],
           "env glue (actions, snapshot, reward, infos)": step_s - s["physics"] - s["observe"] - s["path"],
           "controller act (ChainController)": act_s}
    reference = _reference_times(states)
    total = step_s + act_s
    rows = []
    for name, sec in per.items():
        us = sec / STEPS * 1e6
        ref = reference.get(name.split(" (")[0])
        rows.append([n, name, us, f"{sec / total:.0%}", "" if ref is None else ref, "" if ref is None else
                     f"{ref / us:.1f}x" if us > 0 else ""])
    rows.append([n, "total step (env.step + act)", total / STEPS * 1e6, "100%", "", ""])
    return rows


def _reference_times(states) -> dict[str, float]:
    """Mean microseconds of the numpy reference parts on the recorded states."""
    rng = np.random.default_rng(0)
    out: dict[str, float] = {}

    def mean_us(fn) -> float:
        t0 = time.perf_counter()
        for st in states:
            fn(st)
        return (time.perf_counter() - t0) / len(states) * 1e6

    out["IR"] = mean_us(lambda st: sensors.ir_readings(st, rng))
    out["camera"] = mean_us(lambda st: [sensors.camera_blobs(st, c, rng) for c in sensors.CAMERA_COLOURS])
    out["= observe, all of it"] = mean_us(lambda st: sensors.observe_reference(st, rng))
    out["path test"] = mean_us(analyse_chains_reference)
    return out


def run() -> str:
    rows = _parts(10) + _parts(20)
    return table(f"Per-part time of one step, reference controller driving, D = 1.8 (mean of {STEPS} steps after "
                 f"{WARMUP}; numpy reference timed on every 8th state)",
                 ["N", "part", "us / step", "share", "numpy reference us", "reference / ours"], rows)


if __name__ == "__main__":
    print(run())
