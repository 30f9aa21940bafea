"""The results DB: committed rows, skip of finished keys, failed cells, schema checks, CSV and Parquet export."""

import csv
import dataclasses
import sqlite3

import pytest

from evaluation import PolicySpec, Setup
from evaluation.export import export_csv, export_parquet, samples_path
from evaluation.store import Store, StoreError
from evaluation.sweep import make_cells
from evaluation.trial import Sample, TrialResult

CELL = make_cells([PolicySpec("random")], [Setup(3, None)], [7], 30.0)[0]
RESULT = TrialResult(setup=Setup(3, None), seed=7, policy_seed=CELL.policy_seed, time_limit=30.0, success=False,
                     completion_time=None, first_path_time=None, path_robots=None, steps=250, sim_time=30.0,
                     samples=(Sample(0.0, 0.0, 0, 0.0, 0), Sample(30.0, 0.4, 2, 0.55, 1, (1, 0, 2, 0))))


def test_rows_and_samples_are_stored_and_counted_done(tmp_path):
    with Store(tmp_path / "r.db") as store:
        key = CELL.key("v1")
        store.add_result(key, RESULT)
        assert store.done_keys() == {key.text}
        (row,) = store.trials()
        assert (row["status"], row["seed"], row["prey_distance"], row["behaviour_source"]) == ("ok", 7, None, "policy")
        assert [s["exploration"] for s in store.samples()] == [0.0, 0.4]
        assert store.samples()[1]["n_chain"] == 2
        store.add_result(key, RESULT)  # the same key again replaces, never duplicates
        assert len(store.trials()) == 1 and len(store.samples()) == 2


def test_failed_cells_are_stored_and_not_counted_done(tmp_path):
    with Store(tmp_path / "r.db") as store:
        store.add_failure(CELL.key("v1"), "RuntimeError: boom")
        assert store.done_keys() == set()
        assert store.trials()[0]["error"] == "RuntimeError: boom"
        store.add_result(CELL.key("v1"), RESULT)
        assert [r["status"] for r in store.trials()] == ["ok"]


def test_another_schema_version_is_refused(tmp_path):
    path = tmp_path / "r.db"
    Store(path).close()
    with sqlite3.connect(path) as db:
        db.execute("UPDATE meta SET value='0' WHERE name='schema_version'")
    with pytest.raises(StoreError, match="schema version 0.*version 2"):
        Store(path)


def test_a_foreign_database_or_file_is_refused(tmp_path):
    with sqlite3.connect(tmp_path / "other.db") as db:
        db.execute("CREATE TABLE users (name TEXT)")
    with pytest.raises(StoreError, match="not an evaluation results database"):
        Store(tmp_path / "other.db")
    (tmp_path / "junk.db").write_bytes(b"not a database at all" * 100)
    with pytest.raises(StoreError, match="not a usable SQLite"):
        Store(tmp_path / "junk.db")


def test_export_csv_and_parquet(tmp_path):
    with Store(tmp_path / "r.db") as store:
        store.add_result(CELL.key("v1"), RESULT)
    trials_csv, samples_csv = export_csv(tmp_path / "r.db", tmp_path / "out.csv")
    assert samples_csv == samples_path(tmp_path / "out.csv") == tmp_path / "out_samples.csv"
    with open(trials_csv) as f:
        assert [r["seed"] for r in csv.DictReader(f)] == ["7"]
    with open(samples_csv) as f:
        assert len(list(csv.DictReader(f))) == 2
    pq = pytest.importorskip("pyarrow.parquet", reason="pyarrow is optional: Parquet export needs it")
    trials_pq, samples_pq = export_parquet(tmp_path / "r.db", tmp_path / "out.parquet")
    assert pq.read_table(trials_pq).num_rows == 1 and pq.read_table(samples_pq).num_rows == 2


def test_a_version_1_file_is_upgraded_in_place_and_keeps_its_rows(tmp_path):
    import shutil
    from pathlib import Path

    old = tmp_path / "v1.db"
    shutil.copy(Path(__file__).resolve().parent.parent / "results" / "controller_n10.db", old)
    with sqlite3.connect(old) as db:
        assert db.execute("SELECT value FROM meta WHERE name='schema_version'").fetchone() == ("1",)
        before = db.execute("SELECT key, success, completion_time FROM trials ORDER BY key").fetchall()
    with Store(old) as store:
        rows = store.trials()
        assert [(r["key"], r["success"], r["completion_time"]) for r in rows] == before
        assert all(r["tolerant_success"] is None for r in rows), "version-1 trials were not measured tolerantly"
        store.add_result(CELL.key("v2"), dataclasses.replace(RESULT, tolerant_completion_time=3.0))
        (new,) = store.trials("key = ?", [CELL.key("v2").text])
        assert (new["tolerant_success"], new["tolerant_completion_time"]) == (1, 3.0)
    with sqlite3.connect(old) as db:
        assert db.execute("SELECT value FROM meta WHERE name='schema_version'").fetchone() == ("2",)


def test_rows_are_read_by_key_in_batches_and_missing_keys_are_absent(tmp_path, monkeypatch):
    import evaluation.store as store_module

    monkeypatch.setattr(store_module, "KEYS_PER_QUERY", 2)  # five keys: three queries
    cells = make_cells([PolicySpec("random")], [Setup(3, None)], range(4), 30.0)
    with Store(tmp_path / "r.db") as store:
        for cell in cells:
            store.add_result(cell.key("v1"), dataclasses.replace(RESULT, seed=cell.seed))
        keys = [c.key("v1").text for c in cells[:3]] + ["not stored", cells[0].key("v1").text]
        rows = store.trials_by_key(keys)
    assert sorted(rows) == sorted(keys[:3]) and all(rows[k]["key"] == k for k in rows)
