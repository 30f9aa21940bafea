"""The paper's experimental design (section 5, SPEC 7): setups (N, D), the probability grid, Fig. 6's sets and instants.

Probabilities are the exact grid values 2^-x; the paper prints them rounded (2^-8 as 0.004), and `prob_label` does
the same for figures, so a Fig. 6 set is the same stored cell as the grid point it stands for.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from policies.paper_pair import PAPER_PAIR

NO_PREY_LABEL = "none"


@dataclass(frozen=True, order=True)
class Setup:
    """A group size N and a nest-to-prey distance D in metres; D = None is the no-prey mode of Fig. 6."""

    n_robots: int
    prey_distance: float | None

    @property
    def label(self) -> str:
        d = NO_PREY_LABEL if self.prey_distance is None else f"{self.prey_distance:g}"
        return f"{self.n_robots}x{d}"


def parse_setup(text: str) -> Setup:
    """'10x1.8' -> Setup(10, 1.8); '10xnone' -> no prey."""
    match = re.fullmatch(r"\s*(\d+)\s*x\s*([0-9.]+|none)\s*", text, flags=re.IGNORECASE)
    if not match:
        raise ValueError(f"setup {text!r} is not N x D, e.g. '10x1.8' or '10xnone'")
    d = match.group(2).lower()
    return Setup(int(match.group(1)), None if d == NO_PREY_LABEL else float(d))


GROUP_SIZES = (5, 10, 15, 20)
PREY_DISTANCES = (0.6, 1.2, 1.8, 2.4, 3.0)
PAPER_SETUPS = tuple(Setup(n, d) for n in GROUP_SIZES for d in PREY_DISTANCES if n > 5 or d <= 1.8)
"""The 18 setups of section 5.1: N = 5 only up to D = 1.8."""

GRID_EXPONENTS = tuple(range(11))
PROBABILITY_GRID = tuple(2.0**-x for x in GRID_EXPONENTS)
"""2^-x, x = 0..10, for both P(e->c) and P(c->e) (section 5.1)."""

PARAMETER_GRID = tuple((pe, pc) for pe in PROBABILITY_GRID for pc in PROBABILITY_GRID)
"""The 121 (P(e->c), P(c->e)) pairs of Fig. 5."""

TIME_LIMIT = 10_000.0
"""Seconds a trial may take (section 5.1)."""

TRIALS = 100


@dataclass(frozen=True)
class ParameterSet:
    """A (P(e->c), P(c->e)) pair of Fig. 6 with the note printed under it."""

    p_explore_to_chain: float
    p_chain_to_explore: float
    note: str

    @property
    def pair(self) -> tuple[float, float]:
        return self.p_explore_to_chain, self.p_chain_to_explore


FIG6_SETS = (
    ParameterSet(1.0, 2.0**-1, "stand-in: best for (10, 0.6)"),
    ParameterSet(2.0**-1, 2.0**-4, "stand-in: best for (10, 1.2)"),
    ParameterSet(2.0**-2, 2.0**-6, "stand-in: hand-picked"),
    ParameterSet(*PAPER_PAIR, "paper: best for (10, 1.8) and (10, 2.4)"),
    ParameterSet(2.0**-4, 2.0**-9, "stand-in: best for (10, 3.0)"),
    ParameterSet(2.0**-5, 2.0**-10, "stand-in: hand-picked"),
)
"""The six parameter sets of Fig. 6, high/high on the left to low/low on the right.

The paper's text names only one of them: (0.125, 0.004) = (2^-3, 2^-8), the best for (10, 1.8) and (10, 2.4). The
figure's other values are not in the text we have, so the other five are stand-ins on the grid that follow what
section 5.2 says of them: the two left sets use high values of both probabilities (and explore poorly), the other
four use low P(c->e), and the two right ones are lower than the paper's named set.
"""


def fig6_instants(time_limit: float = TIME_LIMIT) -> tuple[float, ...]:
    """The nine instants of Fig. 6: 0, T/8, ..., T (0, 1250, ..., 10,000 s for the paper's limit).

    The paper does not list its instants; nine evenly spaced ones over the trial, both ends included, are our choice.
    """
    return tuple(time_limit * k / 8 for k in range(9))


def best_pair_stand_in(setup: Setup) -> tuple[float, float]:
    """The pair `paper-best` runs for a setup: the paper's (2^-3, 2^-8) for D = 1.8 and 2.4, stand-ins elsewhere.

    Fig. 5's values are not in the text we have. The stand-ins follow section 5.2: high values of both for the short
    distances (Fig. 6's left sets), the paper's pair for 1.8 and 2.4, and lower values for 3.0.
    """
    by_distance = {0.6: FIG6_SETS[0], 1.2: FIG6_SETS[1], 1.8: FIG6_SETS[3], 2.4: FIG6_SETS[3], 3.0: FIG6_SETS[4]}
    if setup.prey_distance not in by_distance:
        raise ValueError(f"no paper-best pair for setup {setup.label}; the paper's distances are {PREY_DISTANCES}")
    return by_distance[setup.prey_distance].pair


def prob_label(p: float) -> str:
    """A probability as the paper prints it: 2^-x with x shown, e.g. '2^-8 (0.004)'; other values as they are."""
    x = -math.log2(p) if p > 0 else math.inf
    if math.isfinite(x) and abs(x - round(x)) < 1e-9:
        return f"2^-{round(x)} ({p:.3g})" if x else "1"
    return f"{p:.3g}"


def grid_exponent(p: float) -> int | None:
    """x when p = 2^-x on the grid, else None."""
    for x, value in zip(GRID_EXPONENTS, PROBABILITY_GRID):
        if math.isclose(p, value, rel_tol=1e-9):
            return x
    return None
