"""Memory: peak RSS of one env at N = 20, RSS growth over 1,000 resets and over one 10,000 s trial, and over 1,000
batches of the compiled engine; and what a clone's agreement over 3 M rows adds to the peak, chunked (as
`training.imitation.probabilities` runs it) and in one forward pass (the train extra).

Each measurement runs in a fresh interpreter (`python -m benchmarks.memory --child WHAT`), reading VmRSS from
/proc/self/status and the peak from getrusage (Linux). The long run is one full trial length, 83,334 control
steps, at N = 10 with random actions (the controller would take minutes; the env's allocations are the same).
"""

from __future__ import annotations

import importlib.util
import json
import resource
import subprocess
import sys

from benchmarks.common import table

TRIAL_STEPS = 83_334
ENGINE_BATCHES = 1000
ENGINE_WARMUP = 50
AGREEMENT_ROWS = 3_000_000


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _child(what: str) -> dict:
    import numpy as np

    from benchmarks.common import ControllerDriver, RandomDriver, make_env, run_block

    before = _rss_mb()
    if what == "peak":
        env = make_env(20)
        driver = ControllerDriver(env)
        obs, _ = env.reset(seed=0)
        driver.reset(env, 0)
        run_block(env, driver, obs, 2000)  # resets when the chain is done, as the seed's episode ends before 2,000
        return {"after imports MB": before, "peak MB": _peak_mb(), "now MB": _rss_mb()}
    if what == "resets":
        env = make_env(20)
        for seed in range(50):
            env.reset(seed=seed)
        start = _rss_mb()
        for seed in range(1000):
            env.reset(seed=seed)
            env.step({a: np.zeros(6, dtype=np.float32) for a in env.agents})
        return {"start MB": start, "end MB": _rss_mb()}
    if what == "trial":
        env = make_env(10)
        driver = RandomDriver(env)
        obs, _ = env.reset(seed=0)
        samples = []
        for k in range(TRIAL_STEPS):
            obs, *_ = env.step(driver.act(obs))
            if k == 1000 or k == TRIAL_STEPS - 1 or k % 20_000 == 0:
                samples.append(_rss_mb())
        return {"start MB": samples[0], "end MB": samples[-1], "max MB": max(samples)}
    if what == "engine":
        from evaluation.engine import EngineTrial, run_compiled
        from evaluation.setups import Setup

        trials = [EngineTrial(Setup(10, 1.8), seed, time_limit=6.0) for seed in range(4)]
        for _ in range(ENGINE_WARMUP):
            run_compiled(trials)
        start = _rss_mb()
        for _ in range(ENGINE_BATCHES):
            run_compiled(trials)
        return {"start MB": start, "end MB": _rss_mb()}
    if what.startswith("agreement"):
        return _agreement_peak(chunked=what == "agreement-chunked")
    raise ValueError(what)


def _agreement_peak(chunked: bool) -> dict:
    """Peak RSS added by the primitive probabilities of a 128 x 128 clone over AGREEMENT_ROWS random input rows."""
    import numpy as np

    import chainenv
    from policies.learned import ModelCard
    from training.imitation import make_model, probabilities

    card = ModelCard.for_layout(chainenv.parallel_env().layout, "behaviours", previous_primitive=True,
                                schema_params="controller", chain_flags=True)
    model = make_model(card, (128, 128))
    inputs = np.random.default_rng(0).random((AGREEMENT_ROWS, card.input_size), dtype=np.float32)
    before = _peak_mb()
    probabilities(model, inputs, **({} if chunked else {"chunk": len(inputs)}))
    return {"inputs MB": inputs.nbytes / 2**20, "added MB": _peak_mb() - before}


def _run_child(what: str) -> dict:
    out = subprocess.run([sys.executable, "-m", "benchmarks.memory", "--child", what], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def memory_row(engine: dict) -> list[str]:
    """The table row of the compiled engine's measurement (`_child("engine")`)."""
    return [f"{ENGINE_BATCHES:,} compiled-engine batches (run_compiled, 4 trials of N = 10; after {ENGINE_WARMUP})",
            f"{engine['end MB'] - engine['start MB']:+.2f} MB",
            f"{engine['start MB']:.1f} -> {engine['end MB']:.1f} MB"]


def run() -> str:
    peak = _run_child("peak")
    resets = _run_child("resets")
    trial = _run_child("trial")
    engine = _run_child("engine")
    rows = [["one env, N = 20, 2,000 controller steps: peak RSS", f"{peak['peak MB']:.1f} MB",
             f"{peak['after imports MB']:.1f} MB after imports"],
            ["1,000 resets (N = 20, after 50 warm-up resets)", f"{resets['end MB'] - resets['start MB']:+.2f} MB",
             f"{resets['start MB']:.1f} -> {resets['end MB']:.1f} MB"],
            [f"one 10,000 s trial ({TRIAL_STEPS:,} steps, N = 10, random actions, from step 1,000)",
             f"{trial['end MB'] - trial['start MB']:+.2f} MB",
             f"{trial['start MB']:.1f} -> {trial['end MB']:.1f} MB (max {trial['max MB']:.1f})"],
            memory_row(engine), *_agreement_rows()]
    return table("Memory (RSS)", ["measure", "value", "detail"], rows)


def _agreement_rows() -> list[list[str]]:
    """The clone-agreement rows, or one saying they need the train extra."""
    if importlib.util.find_spec("stable_baselines3") is None:
        return [["clone agreement over 3 M rows", "skipped", "needs the train extra (stable-baselines3, torch)"]]
    rows = []
    for what, label in (("agreement-chunked", "65,536 rows a pass"), ("agreement-whole", "one pass")):
        measured = _run_child(what)
        rows.append([f"clone agreement, 128 x 128, {AGREEMENT_ROWS:,} rows, {label}: peak RSS added",
                     f"{measured['added MB']:+.0f} MB", f"inputs {measured['inputs MB']:.0f} MB"])
    return rows


if __name__ == "__main__":
    if "--child" in sys.argv:
        print(json.dumps(_child(sys.argv[sys.argv.index("--child") + 1])))
    else:
        print(run())
