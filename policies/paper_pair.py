"""The paper's named parameter pair, defined once: every default of P(e->c), P(c->e) in this project reads it.

Nouyan & Dorigo (2006) name one pair, the best for (N, D) = (10, 1.8) and (10, 2.4): P(e->c) = 0.125 = 2^-3 and
P(c->e) = 2^-8 = 0.00390625, which the paper prints rounded as 0.004. Both lie on the paper's 2^-x grid (section
5.1), so the exact grid values are the pair; 0.004 itself is not a grid value.
"""

from __future__ import annotations

P_EXPLORE_TO_CHAIN = 2.0**-3
"""P(e->c) per control step: 0.125."""
P_CHAIN_TO_EXPLORE = 2.0**-8
"""P(c->e) per control step: 0.00390625 (the paper prints 0.004)."""
PAPER_PAIR = (P_EXPLORE_TO_CHAIN, P_CHAIN_TO_EXPLORE)
"""(P(e->c), P(c->e)) = (2^-3, 2^-8)."""
