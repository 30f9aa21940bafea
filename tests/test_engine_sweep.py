"""Sweeps and comparisons on the compiled engine (`--engine compiled`): pool rows equal in-process rows and the
engine's own results, a killed sweep resumes to the uninterrupted rows, engines never mix, bad policies refused."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from evaluation import PolicySpec, Setup
from evaluation.cli import main
from evaluation.compare import run_compare
from evaluation.engine import engine_version, run_compiled, trial_of
from evaluation.store import Store, StoreError
from evaluation.sweep import SweepError, make_cells, run_sweep
from tests.test_evaluation_sweep import count_ok, kill_sweep_mid_run, rows

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = PolicySpec("reference", {"p_explore_to_chain": 1.0, "p_chain_to_explore": 0.5})


def cells(seeds=range(3), time_limit=60.0):
    return make_cells([REFERENCE], [Setup(5, 0.6), Setup(5, None)], seeds, time_limit, sample_times=(0.0, time_limit))


def test_compiled_sweep_pool_rows_equal_in_process_rows_and_the_engines_results(tmp_path):
    grid = cells()
    with Store(tmp_path / "pool.db") as store:
        assert run_sweep(grid, store, workers=2, progress=False, engine="compiled")["ok"] == 6
        assert run_sweep(grid, store, workers=2, progress=False, engine="compiled")["skipped"] == 6
        stored = {(r["n_robots"], r["prey_distance"], r["seed"]): r for r in store.trials()}
    with Store(tmp_path / "serial.db") as store:
        run_sweep(grid, store, workers=1, progress=False, engine="compiled")
    assert rows(tmp_path / "pool.db") == rows(tmp_path / "serial.db")
    assert {r["code_version"] for r in stored.values()} == {engine_version("compiled")}
    assert engine_version("compiled") != engine_version("env")
    for result in run_compiled([trial_of(c) for c in grid]):
        row = stored[(result.setup.n_robots, result.setup.prey_distance, result.seed)]
        assert (row["success"], row["steps"], row["completion_time"], row["first_path_time"]) == (
            result.success, result.steps, result.completion_time, result.first_path_time)


def sweep_command(db):
    return [sys.executable, "-m", "evaluation", "sweep", "--policies", "reference:p_explore_to_chain=1.0,"
            "p_chain_to_explore=0.5", "--setups", "5x0.6", "5xnone", "--seeds", "0-127", "--time-limit", "120",
            "--db", str(db), "--workers", "2", "--no-progress", "--engine", "compiled"]


def test_a_killed_compiled_sweep_resumes_to_the_rows_of_an_uninterrupted_one(tmp_path):
    db = tmp_path / "killed.db"
    interrupted = kill_sweep_mid_run(sweep_command(db), db, 32, 120)
    assert 32 <= interrupted < 256, "the kill should land mid-sweep"
    subprocess.run(sweep_command(db), cwd=ROOT, check=True, capture_output=True)
    assert count_ok(db) == 256
    with Store(tmp_path / "clean.db") as store:
        run_sweep(make_cells([REFERENCE], [Setup(5, 0.6), Setup(5, None)], range(128), 120.0), store, workers=1,
                  progress=False, engine="compiled")
    assert rows(db) == rows(tmp_path / "clean.db")


def test_engines_never_mix_in_one_database(tmp_path):
    grid = cells(range(1), 12.0)
    with Store(tmp_path / "one.db") as store:
        run_sweep(grid, store, workers=1, progress=False, engine="compiled")
        with pytest.raises(StoreError, match="code version"):
            run_sweep(grid, store, workers=1, progress=False, engine="env")


@pytest.mark.parametrize("spec", [PolicySpec("random"), PolicySpec("reference", {"use_kernels": False})])
def test_the_compiled_engine_refuses_other_policies_by_name(spec, tmp_path):
    with Store(tmp_path / "x.db") as store:
        with pytest.raises(SweepError, match=f"engine 'compiled' runs only the 'reference'.*{spec.name}"):
            run_sweep(make_cells([spec], [Setup(5, 0.6)], [0], 12.0), store, workers=1, progress=False,
                      engine="compiled")


def test_the_cli_runs_the_compiled_engine_and_names_a_refused_policy(tmp_path, capsys):
    db = tmp_path / "cli.db"
    assert main(["sweep", "--policies", "reference", "--setups", "5x0.6", "--seeds", "0-1", "--time-limit", "12",
                 "--db", str(db), "--workers", "1", "--no-progress", "--engine", "compiled"]) == 0
    assert "2 run" in capsys.readouterr().out
    assert main(["sweep", "--policies", "random", "--setups", "5x0.6", "--seeds", "0", "--time-limit", "12",
                 "--db", str(tmp_path / "r.db"), "--workers", "1", "--no-progress", "--engine", "compiled"]) == 2
    assert "runs only the 'reference' policy" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["sweep", "--preset", "quick", "--db", str(db), "--engine", "pymunk"])


def test_compare_on_the_compiled_engine(tmp_path):
    out = tmp_path / "cmp"
    specs = [REFERENCE, PolicySpec("reference")]
    paths = run_compare(specs, [Setup(5, 0.6)], [0, 1], out, 60.0, workers=1, progress=False, engine="compiled")
    summary, _, paired = (out / "compare.md").read_text().partition("## Paired against")
    assert out / "compare.md" in paths and summary.count("| 5x0.6 |") == 2 and "| 2 |" in summary
    assert paired.count("| 5x0.6 |") == 1, "the second policy paired seed by seed against the first"


def test_a_compiled_sweep_under_ray_gives_the_pool_rows(tmp_path):
    pytest.importorskip("ray", reason="Ray is an optional extra (pip install 'chainenv[ray]')")
    from evaluation.ray_runner import RayBackend

    grid = cells(range(2), 24.0)
    with Store(tmp_path / "ray.db") as store:
        assert run_sweep(grid, store, backend=RayBackend(workers=2), progress=False, engine="compiled")["ok"] == 4
    with Store(tmp_path / "pool.db") as store:
        run_sweep(grid, store, workers=2, progress=False, engine="compiled")
    assert rows(tmp_path / "ray.db") == rows(tmp_path / "pool.db")
