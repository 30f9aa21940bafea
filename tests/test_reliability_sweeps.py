"""Crash-safe sweeps, beyond tests/test_evaluation_sweep.py: kill -9 of a Ray sweep, worker processes killed in the
pool and under Ray (retried), a raising cell on both (a failed row, the sweep goes on), databases of another code
version refused, damaged databases refused however they are read."""

from __future__ import annotations

import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from evaluation import PolicySpec, Setup
from evaluation.store import WALL_CLOCK_COLUMNS, Store, StoreError
from conftest import count_ok
from evaluation.sweep import PoolBackend, make_cells, run_sweep

ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
SETUPS = [Setup(3, 0.6), Setup(3, None)]
TIME_LIMIT = 30.0
FAULTS = "reliability_faults"  # tests/reliability_faults.py, importable by workers (see its docstring)


def rows(db: Path) -> tuple[list[dict], list[dict]]:
    """Trial and sample rows without the columns that differ between runs (ids, wall clock)."""
    with Store(db) as store:
        trials = [{k: v for k, v in r.items() if k not in WALL_CLOCK_COLUMNS} for r in store.trials()]
        samples = [{k: v for k, v in s.items() if k != "trial_id"} for s in store.samples()]
    return trials, samples


def descendants(pid: int) -> list[int]:
    """Every live descendant of `pid`, from /proc (Linux; no psutil needed)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, queue = [], [pid]
    while queue:
        for child in children.get(queue.pop(), []):
            found.append(child)
            queue.append(child)
    return found


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def kill_tree(process: subprocess.Popen) -> int:
    """SIGKILL a process and every descendant (Ray's raylet, GCS and workers), by pid; returns how many."""
    victims = [process.pid, *descendants(process.pid)]
    for pid in victims:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    process.wait()
    deadline = time.monotonic() + 20
    while any(alive(pid) for pid in victims[1:]) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(pid) for pid in victims[1:]), "a killed process survived"
    return len(victims)


# --- kill -9 of a Ray sweep (first in the file: no Ray of this process is running yet) ------------------------------

def test_ray_sweep_killed_mid_run_resumes_to_the_uninterrupted_rows(tmp_path):
    pytest.importorskip("ray", reason="Ray is an optional extra (pip install 'chainenv[ray]')")
    db = tmp_path / "killed.db"
    command = [sys.executable, "-m", "evaluation", "sweep", "--policies", "random", "--setups", "3x0.6", "3xnone",
               "--seeds", "0-15", "--time-limit", str(TIME_LIMIT), "--db", str(db), "--ray", "--workers", "2",
               "--no-progress"]
    sweep = subprocess.Popen(command, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while count_ok(db) < 3 and time.monotonic() < deadline and sweep.poll() is None:
        time.sleep(0.02)
    killed = kill_tree(sweep)
    interrupted = count_ok(db)
    assert killed > 2, "Ray's own processes should have been killed with the driver"
    assert 3 <= interrupted < 32, "the kill should land mid-sweep"
    subprocess.run(command, cwd=ROOT, check=True, capture_output=True, timeout=300)
    assert count_ok(db) == 32
    with Store(tmp_path / "clean.db") as store:
        run_sweep(make_cells([PolicySpec("random")], SETUPS, range(16), TIME_LIMIT), store, workers=1,
                  progress=False)
    assert rows(db) == rows(tmp_path / "clean.db")


# --- workers that die or raise -------------------------------------------------------------------------------------

def fault_cells(tmp_path: Path, fault: str) -> list:
    """Six cheap cells, one of which injects `fault` ('die': kill its worker once; 'raise': raise every time)."""
    spec = (PolicySpec(f"{FAULTS}.DieOnce", {"marker": str(tmp_path / "died")}) if fault == "die"
            else PolicySpec(f"{FAULTS}.Raising", {"fail": True}))
    healthy = make_cells([PolicySpec(f"{FAULTS}.Still")], [Setup(3, 0.6)], range(5), 3.0)
    return healthy[:2] + make_cells([spec], [Setup(3, 0.6)], [0], 3.0) + healthy[2:]


def check_fault(store: Store, tmp_path: Path, fault: str, counts: dict) -> None:
    by_policy = {r["policy"]: r for r in store.trials()}
    assert len(store.trials()) == 6, "nothing lost, nothing duplicated"
    if fault == "die":
        assert counts == {"skipped": 0, "ok": 6, "failed": 0, "successes": 0}
        assert int((tmp_path / "died").read_text()) != os.getpid(), "the fault must kill a worker, not the driver"
        assert by_policy[f"{FAULTS}.DieOnce"]["status"] == "ok"
    else:
        assert counts == {"skipped": 0, "ok": 5, "failed": 1, "successes": 0}
        failed = by_policy[f"{FAULTS}.Raising"]
        assert failed["status"] == "failed" and failed["steps"] is None
        assert "ZeroDivisionError: injected fault in Raising.act" in failed["error"]
        assert "reliability_faults.py" in failed["error"], "the error says where it was raised"


@pytest.fixture
def faults_importable(monkeypatch):
    monkeypatch.syspath_prepend(str(TESTS))  # spawned pool workers inherit sys.path


@pytest.mark.parametrize("fault", ["die", "raise"])
def test_pool_worker_fault_is_retried_or_recorded_and_the_sweep_goes_on(fault, tmp_path, faults_importable):
    with Store(tmp_path / "f.db") as store:
        counts = run_sweep(fault_cells(tmp_path, fault), store, backend=PoolBackend(2), progress=False)
        check_fault(store, tmp_path, fault, counts)


def test_pool_broken_between_two_calls_still_takes_cells(tmp_path, faults_importable):
    """The race that once ended a sweep with BrokenProcessPool: a worker dies, then a cell is submitted before
    `wait` has seen the death. The new cell must run; the dead one must come back lost (to be retried)."""
    from concurrent.futures import wait as wait_futures

    die = fault_cells(tmp_path, "die")[2]
    healthy = fault_cells(tmp_path, "raise")[0]
    backend = PoolBackend(1)
    try:
        dying = backend.submit(die)
        wait_futures([dying], timeout=120)  # the pool is broken now, and the backend has not been told
        assert dying.done()
        fresh = backend.submit(healthy)
        outcomes = {}
        while len(outcomes) < 2:
            outcomes.update(backend.wait([h for h in (dying, fresh) if h not in outcomes]))
    finally:
        backend.close()
    assert outcomes[dying].lost and outcomes[fresh].error is None and outcomes[fresh].result.steps == 25


@pytest.fixture(scope="module")
def ray_session():
    ray = pytest.importorskip("ray", reason="Ray is an optional extra (pip install 'chainenv[ray]')")
    path = os.pathsep.join([str(TESTS), str(ROOT), os.environ.get("PYTHONPATH", "")])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield ray
    ray.shutdown()


@pytest.mark.parametrize("fault", ["die", "raise"])
def test_ray_worker_fault_is_retried_or_recorded_and_the_sweep_goes_on(fault, tmp_path, ray_session,
                                                                       faults_importable):
    from evaluation.ray_runner import RayBackend

    with Store(tmp_path / "f.db") as store:
        counts = run_sweep(fault_cells(tmp_path, fault), store, backend=RayBackend(), progress=False)
        check_fault(store, tmp_path, fault, counts)


# --- code versions and damaged files -------------------------------------------------------------------------------

CELLS = make_cells([PolicySpec("random")], [Setup(3, None)], range(2), 2.0, sample_times=(0.0, 2.0))


def test_a_database_of_another_code_version_is_refused_by_sweeps_and_reports(tmp_path):
    pytest.importorskip("matplotlib", reason="reports draw with matplotlib (the eval extra)")
    from evaluation.report import write_report
    db = tmp_path / "r.db"
    with Store(db) as store:
        run_sweep(CELLS, store, workers=1, progress=False, version="chainenv-0.0.9/measures-1")
        with pytest.raises(StoreError, match="code version chainenv-0.0.9/measures-1; this code is chainenv-"):
            run_sweep(CELLS, store, workers=1, progress=False)
        assert len(store.trials()) == 2, "the refused sweep wrote nothing"
        store.add_result(CELLS[0].key("chainenv-0.1.0/measures-1"), _result(store))  # a mixed DB, made by hand
    with pytest.raises(StoreError, match="from code versions .* would count cells twice"):
        write_report(db, tmp_path / "report")


def _result(store: Store):
    from evaluation.trial import TrialResult

    row = store.trials()[0]
    return TrialResult(setup=Setup(3, None), seed=row["seed"], policy_seed=row["policy_seed"], time_limit=2.0,
                       success=False, completion_time=None, first_path_time=None, path_robots=None,
                       steps=row["steps"], sim_time=row["sim_time"])


DAMAGE_TRIES = 60


def test_damaged_database_pages_give_a_store_error_or_read_exactly_as_before(tmp_path):
    """A damaged file is refused on open or later, naming it; one that is not refused holds exactly the original
    rows (the damage hit unused space: SQLite has no checksums, so there is nothing else to see)."""
    source = tmp_path / "good.db"
    with Store(source) as store:
        run_sweep(make_cells([PolicySpec("random")], [Setup(3, None)], range(30), 3.0,
                             sample_times=[0.12 * k for k in range(25)]), store, workers=1, progress=False)
    with sqlite3.connect(source) as con:
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    good = source.read_bytes()
    good_rows = _dump(source)
    rng = random.Random(6)
    outcomes = {"StoreError": 0, "unused space": 0}
    for attempt in range(DAMAGE_TRIES):
        data = bytearray(good)
        if attempt % 3 == 0:  # truncation at a random point past the header page
            data = data[: rng.randrange(100, len(good))]
        else:  # 256 random bytes somewhere past the header page
            start = rng.randrange(4096, len(good) - 256)
            data[start:start + 256] = bytes(rng.randrange(256) for _ in range(256))
        damaged = tmp_path / f"damaged{attempt}.db"
        damaged.write_bytes(bytes(data))
        try:
            with Store(damaged, read_only=True) as store:
                store.done_keys(), store.trials(), store.samples()
            assert _dump(damaged) == good_rows, f"attempt {attempt}: damaged rows were read without an error"
            outcomes["unused space"] += 1
        except StoreError as error:
            assert str(damaged) in str(error)
            assert damaged.read_bytes() == bytes(data), "a refused file must be left as it was"
            outcomes["StoreError"] += 1
    print(f"\ndamaged databases: {outcomes}")
    assert outcomes["StoreError"] >= DAMAGE_TRIES // 2, outcomes


def _dump(db) -> list[str]:
    con = sqlite3.connect(db)
    try:
        return list(con.iterdump())
    finally:
        con.close()


def test_a_row_changed_behind_its_index_is_found_on_open_and_the_file_kept(tmp_path):
    """One byte of a stored key changed in place: reading the table alone would not notice (the row is well formed),
    SQLite's integrity check does (the key no longer matches its UNIQUE index)."""
    db = tmp_path / "r.db"
    with Store(db) as store:
        run_sweep(CELLS, store, workers=1, progress=False)
        key = store.trials()[0]["key"].encode()
    with sqlite3.connect(db) as con:
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = bytearray(db.read_bytes())
    at = data.index(key) + key.index(b"random")
    data[at] = ord("R")  # 'random' -> 'Random' in the first stored copy of the key
    db.write_bytes(bytes(data))
    for read_only in (False, True):
        with pytest.raises(StoreError, match="integrity check"):
            Store(db, read_only=read_only)
    assert db.read_bytes() == bytes(data)


def test_an_empty_file_is_refused_and_kept_and_a_directory_is_refused(tmp_path):
    (tmp_path / "empty.db").write_bytes(b"")
    with pytest.raises(StoreError, match="empty file"):
        Store(tmp_path / "empty.db")
    assert (tmp_path / "empty.db").read_bytes() == b""
    with pytest.raises(StoreError, match="is a directory"):
        Store(tmp_path)
    with pytest.raises(StoreError, match="cannot be opened"):
        Store(tmp_path / "no_such_folder" / "r.db")
