"""The validation report's statistics and sections (`evaluation.engine_validation`, `evaluation.stats`)."""

from __future__ import annotations

import numpy as np

from chainenv import batch_kernels as bk
from chainenv import kernels
from evaluation import engine_kernels as ek
from evaluation import engine_validation as ev
from evaluation.stats import ks_permutation_test, ks_statistic
from policies import controller_kernels as ck


def test_ks_statistic_is_the_largest_gap_between_the_empirical_distributions():
    assert ks_statistic(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 3.0])) == 0.0
    assert ks_statistic(np.array([1.0, 2.0]), np.array([3.0, 4.0])) == 1.0
    assert abs(ks_statistic(np.array([1.0, 2.0, 3.0, 4.0]), np.array([2.5, 3.5])) - 0.5) < 1e-12


def test_the_permutation_test_accepts_one_distribution_and_rejects_a_shift():
    rng = np.random.default_rng(0)
    same = ks_permutation_test(list(rng.normal(0, 1, 60)), list(rng.normal(0, 1, 60)), permutations=2000)
    shifted = ks_permutation_test(list(rng.normal(0, 1, 60)), list(rng.normal(1, 1, 60)), permutations=2000)
    assert same[1] > 0.05 and shifted[1] < 0.01
    assert np.isnan(ks_permutation_test([], [1.0])[1])


def test_the_sections_read_both_engines_trials(tmp_path):
    cells = ev.outcome_cells(2, 24.0) + ev.fig6_cells(2, 24.0)
    cost = ev.run_trials(tmp_path, cells, workers=1)
    assert set(cost) == {"env", "compiled"} and all(v > 0 for v in cost.values())
    outcomes, _ = ev.outcome_section(tmp_path, 2, 24.0)
    assert sum(line.startswith(f"| {s.label} |") for s in ev.SETUPS for line in outcomes) == len(ev.SETUPS)
    assert any("paired trials" in line for line in outcomes)
    fig6, _ = ev.fig6_section(tmp_path, 24.0)
    assert sum("2 env and 2 compiled trials" in line for line in fig6) == len(ev.FIG6_PAIRS)


def test_the_compiled_loop_is_keyed_on_its_callees_sources():
    """The loop's kernels are closures over a digest of the modules they call, which numba's cache keys on."""
    assert ek.DEPENDENCY_DIGEST == bk.source_digest(kernels, bk, ck)
    for kernel in (ek.run, ek.begin, ek.controller_transition, ek.controller_act):
        assert ek.DEPENDENCY_DIGEST in [cell.cell_contents for cell in kernel.py_func.__closure__]
    assert bk.source_digest(bk) != bk.source_digest(bk, ck)
