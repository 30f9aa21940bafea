"""The paired before/after statistics every controller change is reported with."""

import math

import numpy as np
import pytest

from evaluation.cli import main
from evaluation.paired import compare_runs, mcnemar_exact, sign_flip_p
from evaluation.store import Store


def test_mcnemar_is_the_two_sided_binomial_test_of_the_discordant_seeds():
    assert mcnemar_exact(0, 6) == pytest.approx(2 / 64)
    assert mcnemar_exact(6, 0) == mcnemar_exact(0, 6)
    assert mcnemar_exact(3, 3) == 1.0 and mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(1, 9) == pytest.approx(2 * 11 / 1024)


def test_sign_flips_find_a_consistent_shift_and_not_noise():
    assert sign_flip_p(np.full(12, 0.5)) < 0.001
    assert sign_flip_p(np.array([1.0, -1.0] * 6)) == 1.0


def record(setup, seed, success, time=None):
    return {"setup": setup, "seed": seed, "success": success, "completion_time": time}


def test_runs_are_compared_on_the_seeds_both_hold():
    before = [record("10x1.8", s, s < 4, 100.0 + s) for s in range(10)]
    after = [record("10x1.8", s, s < 8, 50.0 + s / 2) for s in range(12)]  # seeds 10, 11 have no partner
    (row,) = compare_runs(before, after)
    assert (row["seeds"], row["before"], row["after"], row["both"]) == (10, 4, 8, 4)
    assert row["mcnemar_p"] == pytest.approx(mcnemar_exact(0, 4))
    lo, hi = row["difference_ci"]
    assert lo <= 0.4 <= hi and lo > 0, "four more successes in ten seeds, none fewer"
    assert row["time_ratio"] == pytest.approx(0.5) and row["time_p"] < 0.2


def test_the_command_writes_the_table(tmp_path, capsys):
    import json

    for name, n in (("a", 3), ("b", 5)):
        (tmp_path / f"{name}.jsonl").write_text(
            "".join(json.dumps(record("5x0.6", s, s < n, 10.0) | {"tolerant_success": s < n,
                                                                 "tolerant_completion_time": 9.0}) + "\n"
                    for s in range(6)))
    assert main(["paired", str(tmp_path / "a.jsonl"), str(tmp_path / "b.jsonl"), "--out", str(tmp_path / "p.md")]) == 0
    table = (tmp_path / "p.md").read_text()
    assert "| strict | 5x0.6 | 6 | 3 | 5 |" in table and "| tolerant | 5x0.6 | 6 | 3 | 5 |" in table
    assert math.isfinite(float(table.split("| strict | 5x0.6 |")[1].split("|")[6]))
    with pytest.raises(SystemExit):
        main(["paired", str(tmp_path / "missing.jsonl"), str(tmp_path / "b.jsonl")])


def test_results_dbs_pair_by_seed_and_a_db_of_two_policies_is_refused(tmp_path, capsys):
    sweep = ["sweep", "--setups", "5x0.6", "--seeds", "0-3", "--time-limit", "200", "--engine", "compiled",
             "--workers", "1", "--no-progress"]
    fast, slow = "reference", "reference:p_explore_to_chain=0.0009765625,p_chain_to_explore=1.0"
    assert main(sweep + ["--policies", fast, "--db", str(tmp_path / "fast.db")]) == 0
    assert main(sweep + ["--policies", slow, "--db", str(tmp_path / "slow.db")]) == 0
    capsys.readouterr()
    assert main(["paired", str(tmp_path / "slow.db"), str(tmp_path / "fast.db")]) == 0
    (strict,) = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| strict | 5x0.6 |")]
    cells = [c.strip() for c in strict.split("|")]
    successes = []
    for name in ("slow", "fast"):
        with Store(tmp_path / f"{name}.db", read_only=True) as store:
            successes.append(str(sum(row["success"] for row in store.trials())))
    assert cells[3:6] == ["4", *successes]
    assert main(sweep + ["--policies", slow, "--db", str(tmp_path / "fast.db")]) == 0
    with pytest.raises(SystemExit):
        main(["paired", str(tmp_path / "slow.db"), str(tmp_path / "fast.db")])
    assert "more than one policy" in capsys.readouterr().err
