"""Sweeps end to end: process pool vs in-process, failed cells, resume after kill -9, Ray vs pool, CLI errors."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from chainenv import Led, make_action
from evaluation import PolicySpec, Setup
from evaluation.cli import main
from evaluation.store import WALL_CLOCK_COLUMNS, Store
from conftest import count_ok
from evaluation.sweep import PoolBackend, make_cells, run_sweep

ROOT = Path(__file__).resolve().parents[1]
SETUPS = [Setup(3, 0.6), Setup(3, None)]
TIME_LIMIT = 30.0
SAMPLES = (0.0, 15.0, 30.0)


class Exploding:
    """Fails on its first action when `fail` is set (for the failed-cell test)."""

    def __init__(self, seed=None, fail=False):
        self.fail = fail

    def reset(self, agents, seed):
        self.agents = agents

    def act(self, observations):
        if self.fail:
            raise RuntimeError("boom")
        return {a: make_action(0.1, 0.1, Led.BLUE) for a in self.agents}


def rows(db):
    """Trial and sample rows without the columns that differ between runs (ids, wall clock)."""
    with Store(db) as store:
        trials = [{k: v for k, v in r.items() if k not in WALL_CLOCK_COLUMNS} for r in store.trials()]
        samples = [{k: v for k, v in s.items() if k != "trial_id"} for s in store.samples()]
    return trials, samples


def small_cells(seeds=range(3)):
    return make_cells([PolicySpec("random")], SETUPS, seeds, TIME_LIMIT, sample_times=SAMPLES)


def test_tiny_sweep_end_to_end_pool_equals_in_process_and_resumes(tmp_path):
    cells = small_cells()
    with Store(tmp_path / "pool.db") as store:
        counts = run_sweep(cells, store, workers=2, progress=False)
        assert counts == {"skipped": 0, "ok": 6, "failed": 0, "successes": 0}
        assert run_sweep(cells, store, workers=2, progress=False)["skipped"] == 6
    with Store(tmp_path / "serial.db") as store:
        run_sweep(cells, store, workers=1, progress=False)
    pool, serial = rows(tmp_path / "pool.db"), rows(tmp_path / "serial.db")
    assert pool == serial
    assert len(pool[0]) == 6 and len(pool[1]) == 6 * len(SAMPLES)


def test_a_failing_cell_becomes_a_failed_row_and_the_sweep_goes_on(tmp_path):
    specs = [PolicySpec(f"{__name__}.Exploding", {"fail": fail}) for fail in (False, True)]
    cells = make_cells(specs, [Setup(3, 0.6)], [0, 1], 2.0)
    with Store(tmp_path / "f.db") as store:
        assert run_sweep(cells, store, workers=1, progress=False)["failed"] == 2
        by_status = {}
        for row in store.trials():
            by_status.setdefault(row["status"], []).append(row)
        assert len(by_status["ok"]) == 2
        assert all("RuntimeError: boom" in r["error"] for r in by_status["failed"])
        assert run_sweep(cells, store, workers=1, progress=False) == {"skipped": 2, "ok": 0, "failed": 2,
                                                                        "successes": 0}


def sweep_command(db):
    return [sys.executable, "-m", "evaluation", "sweep", "--policies", "random", "--setups", "3x0.6", "3xnone",
            "--seeds", "0-11", "--time-limit", str(TIME_LIMIT), "--db", str(db), "--workers", "2", "--no-progress"]


def kill_sweep_mid_run(command: list[str], db: Path, stored: int, timeout: float) -> int:
    """Start the sweep `command`, kill -9 it and its pool workers once `stored` trials are in `db` (or after
    `timeout` seconds); returns the trials stored by then."""
    sweep = subprocess.Popen(command, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + timeout
    while count_ok(db) < stored and time.monotonic() < deadline and sweep.poll() is None:
        time.sleep(0.05)
    os.killpg(sweep.pid, signal.SIGKILL)  # the sweep and its pool workers, for real
    sweep.wait()
    return count_ok(db)


def test_resume_after_kill_9_gives_the_rows_of_an_uninterrupted_run(tmp_path):
    db = tmp_path / "killed.db"
    interrupted = kill_sweep_mid_run(sweep_command(db), db, 3, 60)
    assert 3 <= interrupted < 24, "the kill should land mid-sweep"
    subprocess.run(sweep_command(db), cwd=ROOT, check=True, capture_output=True)
    assert count_ok(db) == 24
    with Store(tmp_path / "clean.db") as store:
        run_sweep(make_cells([PolicySpec("random")], SETUPS, range(12), TIME_LIMIT), store, workers=1,
                  progress=False)
    assert rows(db) == rows(tmp_path / "clean.db")


def test_ray_runner_gives_the_pool_rows(tmp_path):
    pytest.importorskip("ray", reason="Ray is an optional extra (pip install 'chainenv[ray]')")
    from evaluation.ray_runner import RayBackend

    cells = small_cells(range(2))
    with Store(tmp_path / "ray.db") as store:
        assert run_sweep(cells, store, backend=RayBackend(workers=2), progress=False)["ok"] == 4
    with Store(tmp_path / "pool.db") as store:
        run_sweep(cells, store, backend=PoolBackend(2), progress=False)
    assert rows(tmp_path / "ray.db") == rows(tmp_path / "pool.db")


@pytest.mark.parametrize("argv, culprit", [
    (["sweep", "--policies", "random", "--setups", "3x", "--seeds", "0", "--db", "x.db"], "--setups"),
    (["sweep", "--policies", "random", "--setups", "3x0.6", "--seeds", "5-1", "--db", "x.db"], "--seeds"),
    (["sweep", "--preset", "nope", "--db", "x.db"], "--preset"),
    (["sweep", "--preset", "quick", "--workers", "0", "--db", "x.db"], "--workers"),
    (["sweep", "--policies", "random:p_led", "--setups", "3x0.6", "--seeds", "0", "--db", "x.db"], "--policies"),
    (["sweep", "--setups", "3x0.6", "--db", "x.db"], "--preset"),
    (["export", "missing.db", "--csv", "a.csv"], "db"),
])
def test_bad_arguments_name_the_argument(argv, culprit, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    assert f"argument {culprit}" in capsys.readouterr().err


def test_an_unknown_policy_stops_the_sweep_before_it_starts(tmp_path, capsys):
    argv = ["sweep", "--policies", "nope", "--setups", "3x0.6", "--seeds", "0", "--db", str(tmp_path / "x.db")]
    assert main(argv) == 2
    assert "unknown policy 'nope'" in capsys.readouterr().err
