"""results/learning/paired_models.py on the committed comparison DBs: a model paired with the paper's-pair
controller over seed sets stored in several DBs, and the non-inferiority column."""

import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MIXED = ROOT / "results" / "learning" / "imitation" / "generalist_small_mixed"
MODEL = "models/generalist_small_mixed_behaviours.zip"


def paired(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "results" / "learning" / "paired_models.py"), *args],
                          capture_output=True, text=True, cwd=ROOT)


def rows(table: str) -> dict[str, list[str]]:
    return {cells[1].strip(): [c.strip() for c in cells[2:-1]]
            for cells in (line.split("|") for line in table.splitlines()) if len(cells) > 10 and "x" in cells[1]}


def test_the_controller_pairs_with_a_model_over_two_dbs_counting_a_copied_trial_once():
    dbs = [str(MIXED / "compare.db"), str(MIXED / "confirm.db")]  # confirm.db holds copies of seeds 0-49's trials
    done = paired("--margin", "10", "--before", "reference", *dbs, "--after", MODEL, *dbs)
    assert done.returncode == 0, done.stderr
    table = rows(done.stdout)
    assert len(table) == 18 and all(cells[0] == "100" for cells in table.values()), "seeds 0-99, each once"
    with sqlite3.connect(f"file:{MIXED / 'compare.db'}?mode=ro", uri=True) as db:
        paper_wins = db.execute("select sum(success) from trials where policy = 'reference' and n_robots = 10 "
                                "and prey_distance = 2.4 and seed < 50").fetchone()[0]
    with sqlite3.connect(f"file:{MIXED / 'confirm.db'}?mode=ro", uri=True) as db:
        paper_wins += db.execute("select sum(success) from trials where policy = 'reference' and n_robots = 10 "
                                 "and prey_distance = 2.4 and seed >= 50").fetchone()[0]
    assert int(table["10x2.4"][1]) == paper_wins
    for cells in table.values():
        low = float(cells[3].split("[")[1].split(",")[0])
        assert cells[-1] == ("yes" if low > -10 else "no")
    above = sum(cells[-1] == "yes" for cells in table.values())
    assert f"Interval above -10 pp on {above} of 18 setups." in done.stdout


def test_a_seed_stored_twice_with_different_outcomes_and_bad_arguments_are_refused(tmp_path):
    changed = tmp_path / "confirm.db"
    shutil.copy(MIXED / "confirm.db", changed)
    with sqlite3.connect(changed) as db:
        db.execute("update trials set success = 1 - success where policy = 'reference' and seed = 3 "
                   "and n_robots = 10 and prey_distance = 2.4")
    done = paired("--before", "reference", str(MIXED / "compare.db"), str(changed), "--after", MODEL, str(changed))
    assert done.returncode != 0 and "two different trials of 10x2.4 seed 3" in done.stderr
    missing = paired("--before", "reference", str(tmp_path / "none.db"), "--after", MODEL, str(changed))
    assert missing.returncode == 2 and "no DB at" in missing.stderr
    margin = paired("--margin", "0", "--before", "reference", str(changed), "--after", MODEL, str(changed))
    assert margin.returncode == 2 and "--margin" in margin.stderr
