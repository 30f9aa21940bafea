"""One paper pair and one seed rule: the main job, the controller's defaults and evaluation's trials agree, so the
main job reproduces a stored trial exactly (issue 14)."""

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

from evaluation import PolicySpec, Setup, run_trial
from evaluation.cli import main as evaluation_main
from evaluation.policies import resolve_spec
from evaluation.setups import FIG6_SETS, best_pair_stand_in
from evaluation.stats import PAIR_KEYS
from evaluation.store import Store
from evaluation.sweep import make_cells
from policies import PAPER_PAIR, ChainController, default_policy_seed
from conftest import NO_OUTPUTS
from policies import run as main_job

ROOT = Path(__file__).resolve().parents[1]


def test_the_paper_pair_is_two_to_the_minus_3_and_8_and_every_default_reads_it():
    assert PAPER_PAIR == (2.0**-3, 2.0**-8) == (0.125, 0.00390625)
    assert round(PAPER_PAIR[1], 3) == 0.004  # what the paper prints
    controller = ChainController()
    assert (controller.p_explore_to_chain, controller.p_chain_to_explore) == PAPER_PAIR
    args = main_job.parse_args(NO_OUTPUTS)
    assert (args.p_explore_to_chain, args.p_chain_to_explore) == PAPER_PAIR
    assert resolve_spec(PolicySpec("reference")).params == dict(zip(PAIR_KEYS, PAPER_PAIR))
    assert FIG6_SETS[3].pair == best_pair_stand_in(Setup(10, 1.8)) == best_pair_stand_in(Setup(10, 2.4)) == PAPER_PAIR


def pair_numbers(source: str) -> list[int]:
    """Lines where code (not text) spells 0.004, 0.00390625 or 2 ** -8."""
    tokens = [t for t in tokenize.generate_tokens(io.StringIO(source).readline)
              if t.type in (tokenize.NUMBER, tokenize.OP)]
    lines = [t.start[0] for t in tokens if t.type == tokenize.NUMBER and ast.literal_eval(t.string) in (0.004, 2.0**-8)]
    for a, b, c, d in zip(tokens, tokens[1:], tokens[2:], tokens[3:]):
        if (a.string in ("2", "2.0"), b.string, c.string, d.string) == (True, "**", "-", "8"):
            lines.append(a.start[0])
    return lines


def test_no_module_spells_the_pair_itself():
    owner = ROOT / "policies" / "paper_pair.py"
    sources = [p for package in ("policies", "evaluation", "training", "benchmarks")
               for p in (ROOT / package).glob("*.py")]
    assert len(sources) > 30 and pair_numbers(owner.read_text())  # the check finds the one definition
    spelled = [f"{p.relative_to(ROOT)}:{line}" for p in sources if p != owner for line in pair_numbers(p.read_text())]
    assert spelled == []


def test_the_policy_seed_rule_is_one_function():
    cell = make_cells([PolicySpec("reference")], [Setup(5, 0.6)], [3], 200.0)[0]
    assert cell.policy_seed == default_policy_seed(3) != 3
    assert main_job.parse_args([*NO_OUTPUTS, "--seed", "3"]).policy_seed is None  # the main job derives it the same way


def test_the_main_job_reproduces_the_stored_trial_it_names(tmp_path, capsys):
    argv = ["--robots", "5", "--distance", "0.6", "--seed", "3", "--time-limit", "400", "--quiet", *NO_OUTPUTS,
            "--set", "ir_noise=0.01"]
    assert main_job.main(argv) == 0
    out = capsys.readouterr().out
    policy_seed = int(re.search(r"policy seed (\d+)", out).group(1))
    assert policy_seed == default_policy_seed(3)
    completion = float(re.search(r"a path formed at ([0-9.]+) s", out).group(1))
    # the sweep command it prints stores that very trial
    sweep = re.search(r"python -m evaluation (sweep .*)", out).group(1).split()
    db = tmp_path / "r.db"
    sweep[sweep.index("--db") + 1] = str(db)
    assert evaluation_main([*sweep, "--no-progress"]) == 0
    with Store(db) as store:
        (row,) = store.trials()
    assert (row["seed"], row["policy_seed"], row["config"]) == (3, policy_seed, '{"ir_noise": 0.01}')
    assert row["success"] == 1 and round(row["completion_time"], 1) == completion
    trial = run_trial(PolicySpec("reference"), Setup(5, 0.6), seed=3, time_limit=400.0,
                      config_overrides={"ir_noise": 0.01})
    assert trial.completion_time == pytest.approx(row["completion_time"]) and trial.policy_seed == policy_seed
