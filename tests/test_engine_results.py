"""The compiled engine reproduces recorded trial results exactly.

`tests/data/engine_results.json` is recorded by `python tests/test_engine_results.py --record`: each trial's outcome,
completion and first path times, path, steps and samples. It was first recorded from the engine as it stood before
the speed work of issue 12 (ENGINE_VERSION 1), which left every result the same, and recorded afresh for issue 11's
explore change of the reference controller and the engine's tolerant path test, and for its nest look (session 6;
with `nest_look_steps` 0 the trials gave the fixture before it, bit for bit). A speed change must leave them the
same; a change that means to change results records afresh (and, if it changes the engine itself, bumps
`evaluation.engine.ENGINE_VERSION`). The engine's arithmetic is libm's (atan2, cos, sin, log, hypot, through numba),
so the fixture also stores those functions' bits on fixed arguments, and the test skips (saying why) on a machine
whose libm gives others; tests/test_engine.py's properties hold everywhere.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from evaluation.engine import EngineTrial, run_compiled
from evaluation.setups import Setup

FIXTURE = Path(__file__).parent / "data" / "engine_results.json"
TRIALS = (
    *(EngineTrial(Setup(10, 0.6), seed, 0.125, 2.0**-8) for seed in range(4)),  # to completion
    *(EngineTrial(Setup(20, 0.6), seed, 0.5, 2.0**-6) for seed in (1, 2)),
    EngineTrial(Setup(5, 1.2), 2, 0.25, 2.0**-5, time_limit=1500.0, sample_times=(0.0, 500.0, 1500.0)),
    EngineTrial(Setup(10, 1.8), 5, 0.125, 2.0**-8, time_limit=600.0),  # a path at 461 s, not held by 600 s
    EngineTrial(Setup(10, 1.8), 13, 0.125, 2.0**-8, time_limit=300.0),  # a success after 152 s
    EngineTrial(Setup(15, 2.4), 0, 0.125, 2.0**-8, time_limit=300.0),
    EngineTrial(Setup(10, None), 0, 1.0, 0.5, time_limit=300.0, sample_times=(0.0, 150.0, 300.0),
                config_overrides={"ir_count": 8, "blobs_per_colour": 2}),
)


@numba.njit
def _libm(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.empty((5, x.shape[0]))
    for i in range(x.shape[0]):
        out[0, i] = math.atan2(y[i], x[i])
        out[1, i] = math.cos(x[i])
        out[2, i] = math.sin(x[i])
        out[3, i] = math.log(abs(x[i]))
        out[4, i] = np.hypot(x[i], y[i])
    return out


def platform_probe() -> list[list[float]]:
    """atan2, cos, sin, log and hypot as the engine's numba code evaluates them, on fixed arguments."""
    x, y = np.random.default_rng(2026).uniform(-3.0, 3.0, (2, 256))
    return _libm(x, y).tolist()


def results() -> list[dict]:
    """The trials' results as JSON-ready dicts, without the wall time (the one field that differs per run)."""
    return [json.loads(json.dumps({k: v for k, v in dataclasses.asdict(r).items() if k not in ("wall_time", "setup")}))
            for r in run_compiled(list(TRIALS))]


@pytest.fixture(scope="module")
def expected() -> list[dict]:
    data = json.loads(FIXTURE.read_text())
    if data["probe"] != platform_probe():
        pytest.skip("this machine's libm (through numba) gives other bits than the recording machine's: the "
                    "fixture is specific to that platform (tests/test_engine.py still holds here)")
    return data["results"]


def test_trial_results_are_those_recorded(expected):
    got = results()
    assert len(got) == len(expected) == len(TRIALS)
    for trial, a, b in zip(TRIALS, got, expected):
        assert a == b, f"{trial.setup.label} seed {trial.seed}"


def test_the_fixture_covers_successes_paths_that_break_and_samples(expected):
    assert sum(r["success"] for r in expected) >= 6
    assert any(not r["success"] and r["first_path_time"] is not None for r in expected)
    assert sum(len(r["samples"]) for r in expected) >= 4


if __name__ == "__main__" and "--record" in sys.argv:
    FIXTURE.write_text(json.dumps({"probe": platform_probe(), "results": results()}, indent=1) + "\n")
    print(f"wrote {FIXTURE}")
