"""The benchmark runner's command line, and the MPE2 peer row: found under either name, or skipped with the true
reason (issue 14); the memory run's peak child; the learned section's models are shipped files."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def python(code: str, path: Path | None = None) -> subprocess.CompletedProcess:
    paths = [str(ROOT)] + ([str(path)] if path else [])
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(paths)})


def test_help_lists_the_sections_and_an_unknown_section_is_refused():
    help_text = python("import sys; from benchmarks.__main__ import main; main(['--help'])")
    assert help_text.returncode == 0 and "throughput" in help_text.stdout and "training" in help_text.stdout
    wrong = python("import sys; from benchmarks.__main__ import main; main(['thruput'])")
    assert wrong.returncode == 2 and "unknown section(s) thruput" in wrong.stderr and "Traceback" not in wrong.stderr


def test_the_installed_mpe2_is_found_under_its_own_name():
    pytest.importorskip("mpe2", reason="the MPE2 peer is the `bench` extra")
    from benchmarks.peers import mpe2_simple_spread

    name, module, why_not = mpe2_simple_spread()
    assert why_not == "" and name in ("simple_spread_v4", "simple_spread_v3")
    env = module.parallel_env(N=3, max_cycles=5)
    env.reset(seed=0)
    assert len(env.agents) == 3


REASON = "from benchmarks.peers import mpe2_simple_spread; print(mpe2_simple_spread()[2])"


@pytest.mark.parametrize("files, words", [
    ({}, ["has none of simple_spread_v4, simple_spread_v3"]),  # an mpe2 without simple spread
    ({"simple_spread_v3.py": "import no_such_dependency\n"}, ["mpe2.simple_spread_v3", "no_such_dependency"]),
    ({"simple_spread_v4.py": "parallel_env = None\n"}, []),  # found: no reason
])
def test_a_skipped_mpe2_row_says_the_true_reason(tmp_path, files, words):
    """Stand-in mpe2 packages on the path, shaped like the releases (the reason the row was missing in issue 14)."""
    package = tmp_path / "mpe2"
    package.mkdir()
    (package / "__init__.py").write_text("__version__ = '0.0'\n")
    for name, text in files.items():
        (package / name).write_text(text)
    result = python(REASON, tmp_path)
    assert result.returncode == 0, result.stderr
    assert all(w in result.stdout for w in words) and (words or result.stdout.strip() == ""), result.stdout


def test_without_mpe2_the_reason_says_it_cannot_be_imported(tmp_path):
    result = python(f"import sys; sys.modules['mpe2'] = None; {REASON}")
    assert "mpe2 cannot be imported" in result.stdout and "bench" in result.stdout, result.stdout


def test_the_grid_estimate_reads_the_stored_trial_lengths_by_setup_and_pair():
    """`benchmarks.engine.trial_lengths` on the committed race DB (read-only): its setups, all 121 pairs of each
    (but the one the race may be in the middle of: its first block runs the pairs one after the other), every
    trial's length within the 10,000 s limit."""
    from benchmarks.engine import RACE_DB, TRIAL_STEPS, trial_lengths
    from evaluation.setups import PARAMETER_GRID, Setup

    if not RACE_DB.exists():
        pytest.skip(f"{RACE_DB} is not in this checkout")
    lengths = trial_lengths()
    assert Setup(10, 1.8) in lengths and Setup(10, 2.4) in lengths
    for pairs in lengths.values():
        assert set(pairs) <= set(PARAMETER_GRID)
        assert all(0 < steps <= TRIAL_STEPS for runs in pairs.values() for steps in runs)
    partial = [setup for setup, pairs in lengths.items() if len(pairs) < len(PARAMETER_GRID)]
    assert len(partial) <= 1, f"setups without all {len(PARAMETER_GRID)} pairs: {partial}"
    assert sum(len(runs) for pairs in lengths.values() for runs in pairs.values()) >= 8_000


def test_the_peak_memory_run_goes_on_past_the_end_of_its_episode():
    """Seed 0's chain forms within the 2,000 steps at N = 20; the run resets instead of stepping a finished env."""
    from benchmarks.memory import _child

    measured = _child("peak")
    assert measured["peak MB"] >= measured["after imports MB"] > 0


def test_the_learned_section_times_shipped_models():
    result = python("from pathlib import Path\n"
                    "from benchmarks import learned\n"
                    "for name in learned.MODELS:\n"
                    "    print(name, Path(learned.model_spec(name).params['path']).is_file())")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 4 and all(line.endswith(" True") for line in lines), result.stdout
