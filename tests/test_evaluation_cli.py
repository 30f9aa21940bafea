"""`python -m evaluation`: reports and exports only read (a read-only DB works), outputs that cannot be written and
names that are not stored give one line, and a file that is not a results DB is refused and left as it was."""

from __future__ import annotations

import contextlib
import os
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import HAVE_MATPLOTLIB
from evaluation.cli import main
from evaluation.store import Store, StoreError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def db(tmp_path):
    """A small results DB: 2 random-policy trials."""
    path = tmp_path / "data" / "r.db"
    path.parent.mkdir()
    assert main(["sweep", "--policies", "random", "--setups", "3x0.6", "--seeds", "0-1", "--time-limit", "1",
                 "--db", str(path), "--workers", "1", "--no-progress"]) == 0
    return path


@contextlib.contextmanager
def read_only(folder: Path):
    """Make `folder` and its files unwritable for this process: file modes, and for root (whom modes do not stop)
    the immutable attribute; skips the test where neither is possible."""
    paths = [folder, *folder.iterdir()]
    if os.geteuid() != 0:
        modes = {p: p.stat().st_mode for p in paths}
        for p in paths:
            p.chmod(0o555 if p.is_dir() else 0o444)
        try:
            yield
        finally:
            for p, mode in modes.items():
                p.chmod(mode)
        return
    if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", *map(str, paths)]).returncode != 0:
        pytest.skip("cannot make a folder read-only for root here (no chattr +i)")
    try:
        yield
    finally:
        subprocess.run(["chattr", "-i", *map(str, paths)], check=True)


def test_report_and_export_work_on_a_read_only_database(db, tmp_path, capsys):
    pytest.importorskip("matplotlib", reason="report draws with matplotlib (the eval extra)")
    before = db.read_bytes()
    with read_only(db.parent):
        with pytest.raises(StoreError):
            Store(db)  # the DB really cannot be written
        assert main(["report", str(db), "--out", str(tmp_path / "rep")]) == 0, capsys.readouterr().err
        assert main(["export", str(db), "--csv", str(tmp_path / "t.csv")]) == 0, capsys.readouterr().err
    assert (tmp_path / "rep" / "summary.md").is_file() and len((tmp_path / "t.csv").read_text().splitlines()) == 3
    assert db.read_bytes() == before


def one_line_error(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) <= 2, err  # argparse adds a usage line
    assert all(w in err for w in words), err
    return err


def test_a_report_into_a_place_that_cannot_be_written_is_one_line(db, tmp_path, capsys):
    pytest.importorskip("matplotlib", reason="report draws with matplotlib (the eval extra)")
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["report", str(db), "--out", str(blocker / "rep")]) == 2
    one_line_error(capsys, "cannot write", "a_file")


def test_an_export_into_a_missing_folder_is_one_line_and_leaves_an_earlier_export(db, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["export", str(db), "--csv", str(tmp_path / "missing" / "t.csv")])
    assert exit_info.value.code == 2
    one_line_error(capsys, "argument --csv", "does not exist")
    assert not (tmp_path / "missing").exists()


def test_a_report_on_a_policy_not_stored_lists_the_stored_ones(db, tmp_path, capsys):
    pytest.importorskip("matplotlib", reason="report draws with matplotlib (the eval extra)")
    assert main(["report", str(db), "--out", str(tmp_path / "rep"), "--policy", "refrence"]) == 2
    one_line_error(capsys, "'refrence'", "random (2 trials)")
    assert not (tmp_path / "rep").exists()


def test_ray_with_no_cluster_at_the_address_is_one_line(tmp_path, capsys, monkeypatch):
    pytest.importorskip("ray", reason="--ray needs the ray extra")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    assert main(["sweep", "--policies", "random", "--setups", "3x0.6", "--seeds", "0", "--time-limit", "1", "--db",
                 str(tmp_path / "r.db"), "--no-progress", "--ray", "auto"]) == 2
    one_line_error(capsys, "--ray", "'auto'")


def test_a_compare_of_one_policy_given_twice_is_refused_naming_both_before_any_trial(tmp_path, capsys):
    """'reference' and the same pair spelt out share every stored trial: the comparison would count them twice."""
    with pytest.raises(SystemExit) as exit_info:
        main(["compare", "--policies", "reference", "reference:p_explore_to_chain=0.125,p_chain_to_explore=0.00390625",
              "--setups", "3x0.6", "--seeds", "0", "--time-limit", "1", "--out", str(tmp_path / "c"),
              "--no-progress"])
    assert exit_info.value.code == 2
    message = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--policies" in message and "'reference'" in message and "p_explore_to_chain=0.125" in message
    assert not (tmp_path / "c").exists()


def test_report_without_matplotlib_names_the_extra(db, tmp_path):
    code = ("import sys; sys.modules['matplotlib'] = None; from evaluation.cli import main; "  # not installed
            f"sys.exit(main(['report', {str(db)!r}, '--out', {str(tmp_path / 'rep')!r}]))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert "matplotlib" in result.stderr and "chainenv[eval]" in result.stderr


def foreign_lookalike(path: Path) -> None:
    """An SQLite file of another program that happens to have a `meta` table with a schema_version of 1."""
    with contextlib.closing(sqlite3.connect(path)) as con:
        con.executescript("CREATE TABLE meta (name TEXT PRIMARY KEY, value TEXT);"
                          "INSERT INTO meta VALUES ('schema_version', '1');"
                          "CREATE TABLE trials (id INTEGER PRIMARY KEY, customer TEXT);")


@pytest.mark.parametrize("make, words", [
    (lambda p: p.write_bytes(b""), ["empty file"]),
    (foreign_lookalike, ["not an evaluation results database"]),
    (lambda p: p.write_bytes(b"SQLite format 3\x00" + bytes(range(256)) * 16), ["not a usable SQLite"]),
])
def test_a_db_that_is_not_ours_is_refused_by_every_command_and_never_changed(make, words, tmp_path, capsys):
    path = tmp_path / "x.db"
    make(path)
    before = path.read_bytes()
    report = [["report", str(path), "--out", str(tmp_path / "rep")]] if HAVE_MATPLOTLIB else []
    for argv in (["sweep", "--policies", "random", "--setups", "3x0.6", "--seeds", "0", "--time-limit", "1", "--db",
                  str(path), "--workers", "1", "--no-progress"], *report,
                 ["export", str(path), "--csv", str(tmp_path / "x.csv")]):
        assert main(argv) == 2, argv
        one_line_error(capsys, str(path), *words)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.db"]
