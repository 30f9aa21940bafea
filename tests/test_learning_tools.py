"""The results/learning scripts on the committed DBs: paired_models.py (a model paired with the paper's-pair controller
over seed sets stored in several DBs, the non-inferiority column), select_replicate.py, pick_teacher_pair.py and
same_trials.py."""

import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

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


# --- results/learning/select_replicate.py and pick_teacher_pair.py (session 16) ---

SEED1 = ROOT / "results" / "learning" / "imitation" / "generalist_small_mixed_seed1"
SEED1_MODEL = "models/experiments/generalist_small_mixed_seed1_behaviours.zip"
def select(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "results" / "learning" / "select_replicate.py"), *args],
                          capture_output=True, text=True, cwd=ROOT)


def test_the_replicate_within_10_points_on_more_setups_is_selected_whatever_the_order(tmp_path):
    dbs = [str(MIXED / "compare.db"), str(SEED1 / "compare.db")]  # seeds 0-49; seed 1's DB began as a copy of seed
    for models in ([MODEL, SEED1_MODEL], [SEED1_MODEL, MODEL]):   # 0's controller trials: they count once
        done = select("--db", *dbs, "--models", *models)
        assert done.returncode == 0, done.stderr
        assert f"| `{MODEL}` | 17 of 18 |" in done.stdout and f"| `{SEED1_MODEL}` | 15 of 18 |" in done.stdout
        assert done.stdout.rstrip().endswith(f"selected: {MODEL}")
    short = tmp_path / "compare.db"
    shutil.copy(SEED1 / "compare.db", short)
    with sqlite3.connect(short) as db:
        db.execute("delete from trials where policy != 'reference' and seed = 7 and n_robots = 5")
    done = select("--db", dbs[0], str(short), "--models", MODEL, SEED1_MODEL)
    assert done.returncode != 0 and f"{SEED1_MODEL} ran other seeds or setups" in done.stderr


def test_selection_refuses_a_model_without_the_controllers_seeds_and_a_missing_db(tmp_path):
    done = select("--db", str(MIXED / "compare.db"), "--models", MODEL, SEED1_MODEL)
    assert done.returncode != 0 and f"no trials of {SEED1_MODEL}" in done.stderr  # its trials are elsewhere
    missing = select("--db", str(tmp_path / "none.db"), "--models", MODEL)
    assert missing.returncode == 2 and "no DB at" in missing.stderr


def test_the_teacher_rule_takes_the_best_total_among_pairs_within_5_of_50_everywhere():
    import runpy
    pick = runpy.run_path(str(ROOT / "results" / "learning" / "pick_teacher_pair.py"))
    paper, close, strong, weak = pick["PAPER_PAIR"], (0.0625, 2**-8), (0.015625, 2**-8), (0.03125, 2**-8)
    setups = [(10, 1.8), (10, 2.4), (20, 2.4)]
    table = {paper: dict(zip(setups, (50, 39, 46))), close: dict(zip(setups, (50, 44, 41))),
             strong: dict(zip(setups, (50, 49, 40))), weak: dict(zip(setups, (45, 40, 40)))}
    assert pick["worst_loss"](table, strong) == 6 and pick["worst_loss"](table, close) == 5
    assert pick["picked_pair"](table) == close, "strong has the most successes but loses 6 of 50 at (20, 2.4)"
    table[close][(20, 2.4)] = 40  # nobody qualifies: the least worst loss, then the most successes
    assert pick["picked_pair"](table) == strong


def test_the_committed_screen_gives_the_two_teachers_session_16_trained(tmp_path):
    import runpy
    pick = runpy.run_path(str(ROOT / "results" / "learning" / "pick_teacher_pair.py"))
    table = pick["successes"]()
    assert len(table) == 5 and all(len(by_setup) == 18 for by_setup in table.values())
    assert pick["picked_pair"](table) == (2**-4, 2**-8) and pick["most_successes"](table) == (2**-5, 2**-8)
    short = tmp_path / "screen.db"
    shutil.copy(pick["SCREEN_DB"], short)
    with sqlite3.connect(short) as db:
        db.execute("delete from trials where seed = 4010 and n_robots = 15 and prey_distance = 2.4")
    with pytest.raises(SystemExit, match="has 49 of seeds 4000-4049 at 15x2.4"):
        pick["successes"](short)


TEACHER = ROOT / "results" / "learning" / "imitation" / "generalist_small_teacher_total"


def same_trials(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "results" / "learning" / "same_trials.py"), *args],
                          capture_output=True, text=True, cwd=ROOT)


def test_the_rerun_under_session_17s_code_matches_every_stored_trial_and_one_changed_trial_is_named(tmp_path):
    before, after = TEACHER / "compare.db", TEACHER / "rerun_s17" / "compare.db"
    done = same_trials(str(before), str(after))
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.splitlines() == ["policies.learned.from_file: 900 trials in both, 900 the same, 0 different",
                                        "reference: 900 trials in both, 900 the same, 0 different"]
    changed = tmp_path / "changed.db"
    shutil.copy(after, changed)
    with sqlite3.connect(changed) as db:
        db.execute("update trials set steps = steps + 1 where policy = 'reference' and n_robots = 15 "
                   "and prey_distance = 2.4 and seed = 7")
    done = same_trials(str(before), str(changed))
    assert done.returncode == 1
    assert "reference: 900 trials in both, 899 the same, 1 different" in done.stdout
    assert "reference 15x2.4 seed 7: steps" in done.stdout
    done = same_trials(str(before), str(tmp_path / "none.db"))
    assert done.returncode == 2 and "argument after: no results DB" in done.stderr
