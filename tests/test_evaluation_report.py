"""Reports and comparisons write their files: figures (PNG + SVG) and Markdown, from whatever a DB holds."""

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason="reports draw with matplotlib (the eval extra)")

from evaluation import PolicySpec, Setup  # noqa: E402
from evaluation.cli import main  # noqa: E402
from evaluation.compare import run_compare  # noqa: E402
from evaluation.presets import reference  # noqa: E402
from evaluation.report import write_report  # noqa: E402
from evaluation.setups import FIG6_SETS, fig6_instants  # noqa: E402
from evaluation.stats import bootstrap_median_interval, wilson_interval  # noqa: E402
from evaluation.store import Store  # noqa: E402
from evaluation.sweep import make_cells  # noqa: E402
from evaluation.trial import Sample, TrialResult  # noqa: E402

PAIRS = [(1.0, 0.5), (0.125, 2.0**-8), (0.25, 2.0**-6), (2.0**-4, 2.0**-9)]
SETUPS = [Setup(5, 0.6), Setup(10, 0.6), Setup(10, 1.8), Setup(10, 2.4), Setup(20, 3.0)]


def synthetic_db(path, trials=6):
    """A small DB of made-up reference results: a few pairs on a few setups, and Fig. 6 series."""
    rng = np.random.default_rng(0)
    with Store(path) as store:
        for cell in make_cells([reference(p) for p in PAIRS], SETUPS, range(trials), 10_000.0):
            success = rng.random() < 0.8
            t = float(rng.uniform(100, 3000) * cell.setup.prey_distance) if success else None
            store.add_result(cell.key("v"), result(cell, success, t))
        for cell in make_cells([reference(s.pair) for s in FIG6_SETS[:3]], [Setup(10, None)], range(trials),
                               10_000.0, fig6_instants()):
            samples = tuple(Sample(t, min(1.0, t / 12_000 * rng.random()), int(rng.integers(0, 5)),
                                   float(rng.uniform(0, 1.5)), 1) for t in cell.sample_times)
            store.add_result(cell.key("v"), result(cell, False, None, samples))


def result(cell, success, completion, samples=()):
    return TrialResult(setup=cell.setup, seed=cell.seed, policy_seed=cell.policy_seed, time_limit=cell.time_limit,
                       success=success, completion_time=completion, first_path_time=completion,
                       path_robots=(0, 1) if success else None, steps=10, sim_time=1.2, samples=samples)


def test_report_writes_every_figure_and_the_summary(tmp_path):
    synthetic_db(tmp_path / "r.db")
    written = write_report(tmp_path / "r.db", tmp_path / "out")
    names = {p.name for p in written}
    for figure in ("fig5_best_pairs", "success_heatmaps", "fig6_exploration", "fig7_completion"):
        assert {f"{figure}.png", f"{figure}.svg"} <= names
        assert (tmp_path / "out" / f"{figure}.png").stat().st_size > 10_000
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "## Paper (section 5.2) vs ours, setup by setup" in summary
    assert "| 10x1.8 |" in summary and "not run" in summary  # e.g. 15x1.2 has no data
    assert "left two sets" in summary


def test_report_on_a_db_without_pair_data_skips_figures_and_says_so(tmp_path):
    with Store(tmp_path / "r.db") as store:
        cell = make_cells([PolicySpec("random")], [Setup(3, 0.6)], [0], 30.0)[0]
        store.add_result(cell.key("v"), result(cell, False, None))
    assert main(["report", str(tmp_path / "r.db"), "--out", str(tmp_path / "out")]) == 0
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert summary.count("skipped: no data in this DB") == 4
    assert not list((tmp_path / "out").glob("*.png"))


def test_compare_writes_a_table_and_a_plot(tmp_path):
    policies = [PolicySpec("random"), PolicySpec("random", {"p_led": 0.2})]
    written = run_compare(policies, [Setup(3, 0.6)], [0, 1], tmp_path / "cmp", time_limit=6.0, workers=1,
                          progress=False)
    assert {p.name for p in written} == {"compare.png", "compare.svg", "compare.md"}
    table = (tmp_path / "cmp" / "compare.md").read_text()
    assert "| 3x0.6 | random | 2 | 0 % [0, 66] |" in table and "random(p_led=0.2)" in table
    assert "## Paired against random" in table, "each other policy paired with the first, seed by seed"
    assert "| 3x0.6 | random(p_led=0.2) | 2 | 0 | 0 | +0 pp [+0, +0] | 1.000 | 0 |" in table


def test_intervals():
    lo, hi = wilson_interval(8, 10)
    assert (round(lo, 3), round(hi, 3)) == (0.490, 0.943)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = bootstrap_median_interval([1.0, 2.0, 3.0, 4.0, 100.0])
    assert 1.0 <= lo <= 3.0 <= hi <= 100.0


def test_a_report_of_confirmed_race_leaders_settles_the_best_of_grid_claims_by_the_race(tmp_path):
    from evaluation.setups import PARAMETER_GRID
    from evaluation.store import StoreError

    setup = Setup(10, 2.4)
    with Store(tmp_path / "race.db") as store:  # every pair of the grid raced on two seeds
        for cell in make_cells([reference(p) for p in PARAMETER_GRID], [setup], range(2), 10_000.0):
            store.add_result(cell.key("v"), result(cell, False, None))
    with Store(tmp_path / "other.db") as store:  # the same race by another code version
        for cell in make_cells([reference(p) for p in PARAMETER_GRID[:5]], [setup], range(2), 10_000.0):
            store.add_result(cell.key("w"), result(cell, False, None))
    with Store(tmp_path / "confirm.db") as store:  # its top 3 on 20 fresh seeds: half succeed
        for cell in make_cells([reference(p) for p in PAIRS[:3]], [setup], range(100, 120), 10_000.0):
            success = cell.seed % 2 == 0
            store.add_result(cell.key("v"), result(cell, success, 2_000.0 if success else None))

    def row_of(summary: str) -> str:
        return next(line for line in summary.splitlines() if line.startswith("| 10x2.4 | best success"))

    write_report(tmp_path / "confirm.db", tmp_path / "alone")
    alone = row_of((tmp_path / "alone" / "summary.md").read_text())
    assert "3 of 121 pairs run" in alone and "not settled: too few pairs run" in alone
    assert main(["report", str(tmp_path / "confirm.db"), "--race-db", str(tmp_path / "race.db"), "--out",
                 str(tmp_path / "raced")]) == 0
    summary = (tmp_path / "raced" / "summary.md").read_text()
    assert "the race compared 121 in 10x2.4 pairs" in summary
    raced = row_of(summary)
    assert "the top 3 of 121 pairs raced, confirmed" in raced
    assert "success disagrees: ours below the paper's 97 %" in raced
    assert "(tolerant path test 0 % [0, 16])" in raced, "beside the strict rate (these trials never pass it)"
    with pytest.raises(StoreError, match="from code versions w, not the report's v"):
        write_report(tmp_path / "confirm.db", tmp_path / "mixed", race_db=tmp_path / "other.db")
    with pytest.raises(SystemExit):
        main(["report", str(tmp_path / "confirm.db"), "--race-db", str(tmp_path / "missing.db"), "--out",
              str(tmp_path / "x")])
