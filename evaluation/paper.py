"""What the paper states in section 5.2, and how our data compare, setup by setup and figure by figure.

Each check says which criterion it applies, so the Markdown table can be read without this file. A claim about the
best of 121 pairs can only be settled by a sweep of (nearly) the whole grid: with fewer pairs ours is a lower bound.
"""

from __future__ import annotations

import math

import numpy as np

from evaluation.setups import FIG6_SETS, PAPER_SETUPS, PARAMETER_GRID, TRIALS, Setup, prob_label
from evaluation.stats import Group, best_groups, wilson_interval
from policies.paper_pair import PAPER_PAIR

PAPER_MAX_SUCCESS = {Setup(10, 3.0): 0.77, Setup(15, 3.0): 0.91, Setup(20, 3.0): 0.94}
"""Best success rates the text gives; every other setup reaches at least 97 %."""
OTHERS_MIN_SUCCESS = 0.97
PAPER_BEST_PAIR = {Setup(10, 1.8): PAPER_PAIR, Setup(10, 2.4): PAPER_PAIR}
LOW_DISAGGREGATION = PAPER_PAIR[1]  # "best pairs have P(c->e) <= 2^-8": the named pair's P(c->e)
FULL_GRID_SHARE = 0.9  # share of the 121 pairs a setup needs before a claim about its best pair is settled


def paper_statement(setup: Setup) -> str:
    """The paper's words on one setup, condensed."""
    if setup in PAPER_MAX_SUCCESS:
        parts = [f"best success rate {100 * PAPER_MAX_SUCCESS[setup]:.0f} %"]
    else:
        parts = [f"best success rate >= {100 * OTHERS_MIN_SUCCESS:.0f} %"]
    if setup.prey_distance <= 1.2:
        parts.append("a wide range of pairs reaches 100 %, high values of both do best")
    else:
        parts.append("best pairs have P(c→e) <= 2^-8 and P(e→c) > P(c→e)")
    if setup in PAPER_BEST_PAIR:
        parts.append("best pair (0.125, 0.004)")  # the paper's words: it prints 2^-8 rounded
    return "; ".join(parts)


def setup_rows(groups: list[Group], raced: dict[Setup, int] | None = None) -> list[tuple[str, str, str, str]]:
    """(setup, paper, ours, agreement) for each of the 18 setups. `raced`: per setup, how many pairs a race compared
    before the pairs in `groups` were confirmed (`raced_pairs`); the best-of-grid claims are settled by that count,
    not by the few pairs confirmed."""
    rows = []
    for setup in PAPER_SETUPS:
        best = best_groups(groups, setup, k=len(PARAMETER_GRID))
        if not best:
            rows.append((setup.label, paper_statement(setup), "no data", "not run"))
            continue
        top = best[0]
        compared = (raced or {}).get(setup)
        ours = (f"best {_pair(top.pair)}: {format_rate(top)} of {top.n} trials (tolerant path test "
                f"{format_tolerant_rate(top)}); " + (f"the top {len(best)} of {compared} pairs raced, confirmed"
                                                     if compared else
                                                     f"{len(best)} of {len(PARAMETER_GRID)} pairs run"))
        verdicts = [_success_verdict(setup, top, compared or len(best))] + _trend_verdicts(setup, best)
        if top.n < TRIALS:
            verdicts.append(f"{top.n} trials, not the paper's {TRIALS}")
        rows.append((setup.label, paper_statement(setup), ours, "; ".join(verdicts)))
    return rows


def _pair(pair: tuple[float, float]) -> str:
    return f"({prob_label(pair[0])}, {prob_label(pair[1])})"


def _success_verdict(setup: Setup, top: Group, n_pairs: int) -> str:
    lo, hi = top.rate_interval
    settled = n_pairs >= FULL_GRID_SHARE * len(PARAMETER_GRID)
    if setup in PAPER_MAX_SUCCESS:
        target = PAPER_MAX_SUCCESS[setup]
        if lo <= target <= hi:
            return "success agrees (paper's rate inside our 95 % CI)"
        above = lo > target
    else:
        target = OTHERS_MIN_SUCCESS
        if hi >= target:
            return "success agrees (our CI reaches 97 %)"
        above = False
    if not above and not settled:
        return "success lower, not settled: too few pairs run for a best-of-grid claim"
    return f"success disagrees: ours {'above' if above else 'below'} the paper's {100 * target:.0f} %"


def _trend_verdicts(setup: Setup, ranked: list[Group]) -> list[str]:
    top = ranked[0]
    if len(ranked) < 2:
        return ["parameter trend: one pair run, cannot say"]
    verdicts = []
    if setup.prey_distance <= 1.2:
        perfect = sum(g.rate == 1.0 for g in ranked)
        verdicts.append(f"{perfect} of {len(ranked)} pairs reach 100 %")
        high = top.pair[0] >= 2.0**-2 and top.pair[1] >= 2.0**-4
        verdicts.append("best pair high/high: agrees" if high else "best pair not high/high: disagrees")
    else:
        ok = top.pair[1] <= LOW_DISAGGREGATION * (1 + 1e-9) and top.pair[0] > top.pair[1]
        verdicts.append("best pair has low P(c→e) < P(e→c): agrees" if ok else
                        "best pair does not have P(c→e) <= 2^-8 < P(e→c): disagrees")
    if setup in PAPER_BEST_PAIR:
        same = np.allclose(top.pair, PAPER_BEST_PAIR[setup])
        verdicts.append("same best pair as the paper" if same else "another best pair than the paper's")
    return verdicts


def fig6_rows(series: dict[tuple[float, float], dict[float, dict[str, list[float]]]]) -> list[tuple[str, str, str]]:
    """(paper, ours, agreement) for Fig. 6's statements, from the final instant of each set."""
    final = {pair: by_time[max(by_time)] for pair, by_time in series.items()}
    left = [s.pair for s in FIG6_SETS[:2]]
    right = [s.pair for s in FIG6_SETS[2:]]
    rows = []
    for pairs, paper, test in ((left, "left two sets: median exploration < 25 % at the end", lambda m: m < 0.25),
                               (right, "other four sets: exploration > 85 % at the end", lambda m: m > 0.85)):
        medians = {p: float(np.median(final[p]["exploration"])) for p in pairs if p in final}
        if not medians:
            rows.append((paper, "no data", "not run"))
            continue
        ours = ", ".join(f"{_pair(p)}: {100 * m:.0f} %" for p, m in medians.items())
        agree = all(test(m) for m in medians.values())
        rows.append((paper, ours, ("agrees" if agree else "disagrees") + _partial(len(medians), len(pairs))))
    return rows


def fig7_rows(groups: list[Group]) -> list[tuple[str, str, str]]:
    """(paper, ours, agreement) for Fig. 7: growth of completion time with D, and scaling with N."""
    best = {}
    for setup in PAPER_SETUPS:
        ranked = best_groups(groups, setup, 1)
        if ranked and ranked[0].completion_times:
            best[setup] = ranked[0].median_completion
    rows = []
    slopes = []
    for n in sorted({s.n_robots for s in best}):
        points = sorted((s.prey_distance, t) for s, t in best.items() if s.n_robots == n)
        if len(points) >= 3:
            d, t = np.log([p[0] for p in points]), np.log([p[1] for p in points])
            slopes.append((n, float(np.polyfit(d, t, 1)[0])))
    paper = "completion time grows more than linearly with D (log-log slope > 1)"
    if slopes:
        ours = ", ".join(f"N = {n}: slope {s:.2f}" for n, s in slopes)
        rows.append((paper, ours, "agrees" if all(s > 1 for _, s in slopes) else "disagrees"))
    else:
        rows.append((paper, "fewer than 3 distances with successes per N", "not run"))
    ratios = []
    for d in sorted({s.prey_distance for s in best}):
        sizes = sorted(s.n_robots for s in best if s.prey_distance == d)
        if len(sizes) >= 2:
            small, large = best[Setup(sizes[0], d)] * sizes[0], best[Setup(sizes[-1], d)] * sizes[-1]
            ratios.append((d, sizes[0], sizes[-1], large / small))
    paper = "normalised completion time scales well with N (ours: largest N within 2x of smallest N)"
    if ratios:
        ours = ", ".join(f"D = {d:g}: N {a}->{b} x{r:.2f}" for d, a, b, r in ratios)
        rows.append((paper, ours, "agrees" if all(r <= 2 for *_, r in ratios) else "disagrees"))
    else:
        rows.append((paper, "fewer than 2 group sizes per distance", "not run"))
    return rows


def _partial(found: int, wanted: int) -> str:
    return "" if found == wanted else f" (only {found} of {wanted} sets run)"


def format_rate(g: Group) -> str:
    """'97 % [91, 99]' — a success rate with its Wilson interval."""
    return rate_text(g.successes, g.n)


def format_tolerant_rate(g: Group) -> str:
    """The success rate under the tolerant path test, or '—' where the trials were not measured so."""
    return "—" if g.tolerant_successes is None else rate_text(g.tolerant_successes, g.n)


def rate_text(successes: int, n: int) -> str:
    """'97 % [91, 99]' from counts; '—' without trials."""
    if n == 0:
        return "—"
    lo, hi = wilson_interval(successes, n)
    rate = successes / n if n else math.nan
    return f"{100 * rate:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def format_seconds(value: float) -> str:
    return "—" if not math.isfinite(value) else f"{value:,.0f}"
