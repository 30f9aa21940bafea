"""Named sweeps of the reference controller: `quick`, `paper-best`, `paper-full` (Fig. 5) and `fig6`.

Each preset builds its cells for a number of trials and a time limit (the paper's by default, or smaller).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from evaluation.policies import PolicySpec
from evaluation.setups import (FIG6_SETS, PAPER_SETUPS, PARAMETER_GRID, TIME_LIMIT, TRIALS, Setup,
                               best_pair_stand_in, fig6_instants)
from evaluation.sweep import Cell, make_cells

FIG6_SETUP = Setup(10, None)
QUICK_PAIRS = (FIG6_SETS[0].pair, FIG6_SETS[1].pair, FIG6_SETS[3].pair)
QUICK_SETUPS = (Setup(5, 0.6), Setup(10, 0.6), Setup(10, 1.2))
QUICK_FIG6_TRIALS = 2


def reference(pair: tuple[float, float]) -> PolicySpec:
    """The reference controller with (P(e->c), P(c->e))."""
    return PolicySpec("reference", {"p_explore_to_chain": pair[0], "p_chain_to_explore": pair[1]})


def _fig6(trials: int, time_limit: float, sets: tuple = FIG6_SETS) -> list[Cell]:
    return make_cells([reference(s.pair) for s in sets], [FIG6_SETUP], range(trials), time_limit,
                      sample_times=fig6_instants(time_limit))


def _quick(trials: int, time_limit: float) -> list[Cell]:
    return (make_cells([reference(p) for p in QUICK_PAIRS], QUICK_SETUPS, range(trials), time_limit)
            + _fig6(min(trials, QUICK_FIG6_TRIALS), time_limit, (FIG6_SETS[0], FIG6_SETS[3])))


def _paper_best(trials: int, time_limit: float) -> list[Cell]:
    return [cell for setup in PAPER_SETUPS
            for cell in make_cells([reference(best_pair_stand_in(setup))], [setup], range(trials), time_limit)]


def _paper_full(trials: int, time_limit: float) -> list[Cell]:
    return make_cells([reference(p) for p in PARAMETER_GRID], PAPER_SETUPS, range(trials), time_limit)


@dataclass(frozen=True)
class Preset:
    """A named sweep: its cells for `trials` seeds (0 .. trials-1) and a time limit in simulated seconds."""

    description: str
    trials: int
    time_limit: float
    build: Callable[[int, float], list[Cell]]

    def cells(self, trials: int | None = None, time_limit: float | None = None) -> list[Cell]:
        return self.build(trials or self.trials, time_limit or self.time_limit)


PRESETS = {
    "quick": Preset("3 pairs x (5, 0.6), (10, 0.6), (10, 1.2) x 10 trials, plus 2 Fig. 6 sets x 2 no-prey trials, "
                    "all 600 s: a few minutes on a laptop", 10, 600.0, _quick),
    "paper-best": Preset("one pair per setup (the paper's named pair for D = 1.8 and 2.4, documented stand-ins "
                         "elsewhere) x 18 setups x 100 trials of 10,000 s", TRIALS, TIME_LIMIT, _paper_best),
    "paper-full": Preset("Fig. 5: 121 pairs x 18 setups x 100 trials of 10,000 s (217,800 trials)", TRIALS,
                         TIME_LIMIT, _paper_full),
    "fig6": Preset("Fig. 6: 6 parameter sets x N = 10 without prey x 100 trials of 10,000 s, sampled at nine "
                   "instants", TRIALS, TIME_LIMIT, _fig6),
}
