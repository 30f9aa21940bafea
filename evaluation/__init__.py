"""Evaluation of chainenv policies: trials, the paper's measures and experiments, sweeps, reports, comparisons.

    from evaluation import PolicySpec, Setup, run_trial
    result = run_trial(PolicySpec("random"), Setup(10, 1.8), seed=0, time_limit=600)

`python -m evaluation --help` lists the sweep, report, compare and export commands.
"""

from __future__ import annotations

from evaluation.measures import ChainMeasures, ExplorationGrid, chain_measures
from evaluation.policies import (ArrayPolicy, Policy, PolicySpec, PolicyUnavailable, RandomPolicy, make_policy,
                                 register_policy)
from evaluation.setups import FIG6_SETS, PAPER_SETUPS, PARAMETER_GRID, PROBABILITY_GRID, Setup, fig6_instants
from evaluation.trial import Sample, TrialResult, run_trial

__all__ = ["FIG6_SETS", "PAPER_SETUPS", "PARAMETER_GRID", "PROBABILITY_GRID", "ArrayPolicy", "ChainMeasures",
           "ExplorationGrid", "Policy", "PolicySpec", "PolicyUnavailable", "RandomPolicy", "Sample", "Setup",
           "TrialResult", "chain_measures", "fig6_instants", "make_policy", "register_policy", "run_trial"]
