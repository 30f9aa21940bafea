"""F-Race on a results DB: a hopeless candidate is dropped early, a rerun replays the race from the stored trials."""

import json

import numpy as np
import pytest

from evaluation import PolicySpec, Setup
from evaluation.cli import main
from evaluation.race import confirm, markdown, race
from evaluation.setups import prob_label
from evaluation.store import Store

FAST = {"p_explore_to_chain": 1.0, "p_chain_to_explore": 0.5}
CANDIDATES = [PolicySpec("reference", FAST), PolicySpec("random"),
              PolicySpec("reference", {**FAST, "finished_reach": 0.30})]
"""Candidates 0 and 2 are the same controller (0.30 is the default reach) under two labels: they tie on every seed,
so the race can drop neither, while random, which never forms a path, ranks last everywhere."""
INSTANCES = [(Setup(5, 0.6), seed) for seed in range(8)]


def test_a_hopeless_candidate_is_dropped_and_a_rerun_replays_without_new_trials(tmp_path):
    with Store(tmp_path / "race.db") as store:
        first = race("5x0.6", CANDIDATES, INSTANCES, store, 300.0, block=4, first_test=4, workers=1, progress=False)
        assert first.dropped_at == {1: 4}, "random never forms a path: out after the first test"
        np.testing.assert_array_equal(first.costs[:, 0], first.costs[:, 2])  # the twins, seed by seed
        assert first.trials_run == 3 * 4 + 2 * 4
        stored = len(store.trials())
        again = race("5x0.6", CANDIDATES, INSTANCES, store, 300.0, block=4, first_test=4, workers=1, progress=False)
        assert len(store.trials()) == stored, "everything came from the DB"
    assert again.dropped_at == first.dropped_at and again.log == first.log
    np.testing.assert_array_equal(again.costs, first.costs)


def test_bad_race_arguments_are_refused_by_name(tmp_path):
    with Store(tmp_path / "r.db") as store:
        with pytest.raises(ValueError, match="listed twice"):
            race("x", [PolicySpec("random")] * 2, INSTANCES, store, 10.0, progress=False)
    args = ["race", "--setups", "5x0.6", "--seeds", "0-3", "--db", str(tmp_path / "r.db"), "--out", str(tmp_path)]
    with pytest.raises(SystemExit):
        main(args)  # neither --policies nor --pairs
    with pytest.raises(SystemExit):
        main(args + ["--pairs", "paper", "--policies", "random"])


def test_a_race_on_the_compiled_engine_stores_compiled_trials_under_the_config_it_was_given(tmp_path):
    from evaluation.engine import engine_version

    db = tmp_path / "race.db"
    args = ["race", "--policies", "reference:p_explore_to_chain=1.0,p_chain_to_explore=0.5",
            "reference:p_explore_to_chain=0.5,p_chain_to_explore=0.25", "--setups", "5x0.6", "--seeds", "0-3",
            "--block", "4", "--first-test", "4", "--time-limit", "200", "--engine", "compiled", "--set",
            "max_speed=0.25", "--db", str(db), "--out", str(tmp_path), "--workers", "1", "--no-progress"]
    assert main(args) == 0
    with Store(db) as store:
        rows = store.trials()
    assert len(rows) == 8 and {r["code_version"] for r in rows} == {engine_version("compiled")}
    assert {r["config"] for r in rows} == {'{"max_speed": 0.25}'}
    assert "## 5x0.6" in (tmp_path / "race.md").read_text()


def test_confirmation_reruns_the_leaders_on_fresh_seeds_and_resumes(tmp_path):
    with Store(tmp_path / "race.db") as store:
        result = race("5x0.6", CANDIDATES, INSTANCES, store, 300.0, block=4, first_test=4, workers=1, progress=False)
        confirmation = confirm(result, [100, 101, 102], store, 300.0, top=2, workers=1)
        assert confirmation.leaders == result.ranking()[:2] and 1 not in confirmation.leaders, "random was dropped"
        assert [seed for _, seed in confirmation.instances] == [100, 101, 102]
        rows = {(r["policy"], r["params"], r["seed"]): r for r in store.trials()}
        for k, j in enumerate(confirmation.leaders):
            for i, (_, seed) in enumerate(confirmation.instances):
                spec = result.candidates[j]
                row = next(r for (name, params, s), r in rows.items()
                           if name == spec.name and json.loads(params) == dict(spec.params) and s == seed)
                expected = row["completion_time"] if row["success"] else np.inf
                assert confirmation.costs[i, k] == expected, "each cost is the stored trial's"
        stored = len(store.trials())
        again = confirm(result, [100, 101, 102], store, 300.0, top=2, workers=1)
        assert len(store.trials()) == stored, "a rerun takes every confirmation trial from the DB"
        np.testing.assert_array_equal(again.costs, confirmation.costs)
        with pytest.raises(ValueError, match="raced on; confirmation needs fresh seeds"):
            confirm(result, [7, 8], store, 300.0)
    text = markdown([result], 300.0, 0.05)
    assert "## Confirmed leaders (Fig. 5)" in text and "Confirmed on 3 fresh instances (seeds 100-102)" in text


def test_the_race_command_confirms_each_race_into_its_own_db(tmp_path):
    args = ["race", "--policies", "reference:p_explore_to_chain=1.0,p_chain_to_explore=0.5",
            "reference:p_explore_to_chain=0.5,p_chain_to_explore=0.25", "--setups", "5x0.6", "--seeds", "0-3",
            "--block", "4", "--first-test", "4", "--time-limit", "200", "--engine", "compiled",
            "--db", str(tmp_path / "race.db"), "--out", str(tmp_path), "--workers", "1", "--no-progress"]
    with pytest.raises(SystemExit):
        main(args + ["--confirm-seeds", "3-5"])  # seed 3 is raced on
    with pytest.raises(SystemExit):
        main(args + ["--confirm-db", str(tmp_path / "c.db")])  # no --confirm-seeds
    assert not (tmp_path / "race.db").exists(), "refused before any trial"
    assert main(args + ["--confirm-seeds", "10-11", "--confirm-top", "1", "--confirm-db", str(tmp_path / "c.db")]) == 0
    with Store(tmp_path / "c.db") as store:
        confirmed = store.trials()
    assert sorted(r["seed"] for r in confirmed) == [10, 11] and len({r["params"] for r in confirmed}) == 1
    leader = json.loads(confirmed[0]["params"])
    with Store(tmp_path / "race.db") as store:
        assert {r["seed"] for r in store.trials()} == {0, 1, 2, 3}
    label = f"({prob_label(leader['p_explore_to_chain'])}, {prob_label(leader['p_chain_to_explore'])})"
    assert f"| 5x0.6 | {label} " in (tmp_path / "race.md").read_text(), "the summary names the confirmed leader"
