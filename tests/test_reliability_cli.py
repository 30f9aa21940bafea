"""Bad command-line arguments, run as real subprocesses: exit code 2 and one line that names the argument, never a
traceback. Each case starts a fresh interpreter (about a second), so the cases are the ones not already covered
in-process by tests/test_evaluation_sweep.py."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import HAVE_MATPLOTLIB
ROOT = Path(__file__).resolve().parents[1]
RUN_OK = ["--quiet", "--time-limit", "1", "--gif", "", "--png", ""]


def run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def assert_clear_error(result: subprocess.CompletedProcess, *words: str) -> None:
    assert "Traceback" not in result.stderr, result.stderr
    assert result.returncode == 2, (result.returncode, result.stderr)
    for word in words:
        assert word in result.stderr, result.stderr


@pytest.mark.parametrize("argv, words", [
    (["--robots", "0"], ["n_robots", "must be >= 1"]),
    (["--robots", "x"], ["argument --robots", "invalid int value"]),
    (["--robots", "5000"], ["n_robots", "30 %"]),
    (["--p-explore-to-chain", "2"], ["argument --p-explore-to-chain", "not a probability"]),
    (["--p-chain-to-explore", "nan"], ["argument --p-chain-to-explore", "not a probability"]),
    (["--distance", "9"], ["prey_distance", "does not fit"]),
    (["--distance", "inf"], ["prey_distance", "finite"]),
    (["--time-limit", "0"], ["argument --time-limit"]),
    (["--time-limit", "inf"], ["--time-limit"]),
    (["--time-limit", "nan"], ["--time-limit"]),
    (["--seed", "-1"], ["--seed"]),
])
def test_main_job_refuses_bad_arguments_by_name(argv, words, tmp_path):
    result = run(["-m", "policies.run", *RUN_OK, *argv], tmp_path)
    assert_clear_error(result, *words)


def sweep(*args: str) -> list[str]:
    return ["-m", "evaluation", "sweep", "--policies", "random", "--setups", "3x0.6", "--seeds", "0",
            "--time-limit", "1", "--db", "x.db", "--workers", "1", "--no-progress", *args]


@pytest.mark.parametrize("args, words", [
    (["--setups", "0x0.6"], ["argument --setups", "'n_robots' = 0"]),
    (["--setups", "3x9"], ["argument --setups", "'prey_distance' = 9.0"]),
    (["--setups", "5000x1.2"], ["argument --setups", "30 %"]),
    (["--seeds", "-1"], ["argument --seeds"]),
    (["--seeds", "1-"], ["argument --seeds"]),
    (["--seeds", "99999999999999999999"], ["argument --seeds"]),
    (["--workers", "-1"], ["argument --workers"]),
    (["--workers", "1.5"], ["argument --workers"]),
    (["--time-limit", "nan"], ["argument --time-limit", "finite"]),
    (["--time-limit", "inf"], ["argument --time-limit", "finite"]),
    (["--policies", "reference:p_explore_to_chain=2"], ["policy reference", "p_explore_to_chain = 2.0"]),
    (["--policies", "reference:nonsense=1"], ["policy reference", "unknown controller parameter 'nonsense'"]),
])
def test_sweep_refuses_bad_arguments_by_name_before_writing_anything(args, words, tmp_path):
    result = run(sweep(*args), tmp_path)
    assert_clear_error(result, *words)
    assert not (tmp_path / "x.db").exists() or _trial_count(tmp_path / "x.db") == 0


def _trial_count(db: Path) -> int:
    import sqlite3

    with sqlite3.connect(db) as con:
        return con.execute("SELECT count(*) FROM trials").fetchone()[0]


@pytest.mark.parametrize("damage", ["random_bytes", "truncated"])
def test_every_command_refuses_a_damaged_database(damage, tmp_path):
    db = tmp_path / "x.db"
    assert run(sweep("--seeds", "0-5"), tmp_path).returncode == 0
    import sqlite3

    with sqlite3.connect(db) as con:
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = db.read_bytes()
    db.write_bytes(bytes(range(256)) * 64 if damage == "random_bytes" else data[: len(data) // 2])
    report = [["-m", "evaluation", "report", "x.db", "--out", "rep"]] if HAVE_MATPLOTLIB else []
    for args in (sweep(), *report, ["-m", "evaluation", "export", "x.db", "--csv", "x.csv"]):
        result = run(args, tmp_path)
        assert_clear_error(result, "x.db")
        assert "malformed" in result.stderr or "not a database" in result.stderr, result.stderr
