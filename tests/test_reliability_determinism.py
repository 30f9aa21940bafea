"""One trial, bit-identical in-process (twice), in the process pool and as a Ray task: every field but wall time."""

from __future__ import annotations

import dataclasses

import pytest

from evaluation import PolicySpec, Setup, run_trial
from evaluation.sweep import PoolBackend, code_version, make_cells

SPEC = PolicySpec("reference", {"p_explore_to_chain": 0.125, "p_chain_to_explore": 2.0**-8})
SETUP = Setup(5, 0.6)
TIME_LIMIT = 200.0
SAMPLES = (0.0, 50.0, 100.0, 200.0)
SEED = 3


def comparable(result):
    """Every field of a TrialResult except the wall-clock one."""
    assert [f.name for f in dataclasses.fields(result) if "wall" in f.name] == ["wall_time"]
    return dataclasses.replace(result, wall_time=0.0)


@pytest.fixture(scope="module")
def cell():
    (cell,) = make_cells([SPEC], [SETUP], [SEED], TIME_LIMIT, sample_times=SAMPLES)
    return cell


@pytest.fixture(scope="module")
def in_process(cell):
    return run_trial(cell.policy, cell.setup, cell.seed, policy_seed=cell.policy_seed, time_limit=cell.time_limit,
                     sample_times=cell.sample_times)


def test_repeated_in_process_runs_are_identical(cell, in_process):
    again = run_trial(cell.policy, cell.setup, cell.seed, policy_seed=cell.policy_seed, time_limit=cell.time_limit,
                      sample_times=cell.sample_times)
    assert comparable(again) == comparable(in_process)
    assert in_process.success and in_process.steps > 100, "the trial should exercise chains, not stop at once"
    other = run_trial(cell.policy, cell.setup, cell.seed + 1, time_limit=cell.time_limit,
                      sample_times=cell.sample_times)
    assert comparable(other) != comparable(in_process), "a different seed must give a different trial"


def test_process_pool_gives_the_in_process_trial(cell, in_process):
    backend = PoolBackend(1)
    try:
        handle = backend.submit(cell)
        ((done, outcome),) = backend.wait([handle])
    finally:
        backend.close()
    assert done is handle and outcome.error is None and outcome.code_version == code_version()
    assert comparable(outcome.result) == comparable(in_process)


def test_ray_task_gives_the_in_process_trial(cell, in_process):
    pytest.importorskip("ray", reason="Ray is an optional extra (pip install 'chainenv[ray]')")
    from evaluation.ray_runner import RayBackend

    backend = RayBackend(workers=1)
    try:
        handle = backend.submit(cell)
        ((_, outcome),) = backend.wait([handle])
    finally:
        backend.close()
    assert outcome.error is None and outcome.code_version == code_version()
    assert comparable(outcome.result) == comparable(in_process)
