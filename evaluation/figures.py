"""The paper's figures (5, 6, 7) and a success heatmap per setup, drawn with matplotlib's Agg backend.

Each function draws from whatever the data hold and returns the files it wrote (PNG and SVG), or [] when there is
nothing to draw, so that a report on part of a sweep skips what it cannot show.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evaluation.setups import GRID_EXPONENTS, PROBABILITY_GRID, Setup, grid_exponent, prob_label  # noqa: E402
from evaluation.stats import Group, best_groups  # noqa: E402
from policies.atomic import atomic_path  # noqa: E402

PE, PC = "P(e→c)", "P(c→e)"
RANK_OFFSETS = (-0.22, 0.0, 0.22)
EXPLORATION, REACH = "exploration", "chain_reach"


def save(fig: plt.Figure, out: Path, name: str) -> list[Path]:
    """Write a figure as PNG (150 dpi) and SVG; returns both paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{name}.png", out / f"{name}.svg"]
    for path in paths:
        with atomic_path(path) as temporary:
            fig.savefig(temporary, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return paths


def prey_setups(groups: list[Group]) -> list[Setup]:
    """Setups with a prey and parameter pairs, in (N, D) order."""
    return sorted({g.setup for g in groups if g.pair is not None and g.setup.prey_distance is not None})


def fig5_best_pairs(groups: list[Group], out: Path) -> list[Path]:
    """Fig. 5: the three best pairs per prey distance, one panel per group size."""
    setups = prey_setups(groups)
    sizes = sorted({s.n_robots for s in setups})
    if not sizes:
        return []
    distances = sorted({s.prey_distance for s in setups})
    fig, axes = plt.subplots(1, len(sizes), figsize=(3.6 * len(sizes) + 1, 4.2), sharey=True, squeeze=False)
    for ax, n in zip(axes[0], sizes):
        for xi, d in enumerate(distances):
            for offset, g in zip(RANK_OFFSETS, best_groups(groups, Setup(n, d))):
                x = xi + offset
                ax.plot([x, x], g.pair, color="0.7", lw=1, zorder=1)
                ax.scatter([x], [g.pair[0]], marker="o", color="tab:blue", zorder=2)
                ax.scatter([x], [g.pair[1]], marker="v", color="tab:red", zorder=2)
                ax.annotate(f"{100 * g.rate:.0f}%", (x, 1.5), ha="center", fontsize=7, rotation=90, va="bottom")
        ax.set_yscale("log", base=2)
        ax.set_ylim(2.0**-11, 2.0**2.2)
        ax.set_xticks(range(len(distances)), [f"{d:g}" for d in distances])
        ax.set_xlim(-0.6, len(distances) - 0.4)
        ax.set_title(f"N = {n}")
        ax.set_xlabel("prey distance D (m)")
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("probability per control step")
    axes[0][0].scatter([], [], marker="o", color="tab:blue", label=PE)
    axes[0][0].scatter([], [], marker="v", color="tab:red", label=PC)
    axes[0][0].legend(loc="lower left", fontsize=8)
    fig.suptitle("Fig. 5: three best (P(e→c), P(c→e)) per setup (ranks left to right; success rate on top)")
    return save(fig, out, "fig5_best_pairs")


def success_heatmaps(groups: list[Group], out: Path) -> list[Path]:
    """Success rate over the 11 x 11 grid for every setup with grid data (blank: not run)."""
    setups = [s for s in prey_setups(groups) if any(_on_grid(g) and g.setup == s for g in groups)]
    if not setups:
        return []
    cols = min(5, len(setups))
    rows = math.ceil(len(setups) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols + 1, 3.3 * rows), squeeze=False)
    fig.subplots_adjust(wspace=0.35, hspace=0.45)
    for ax in axes.flat[len(setups):]:
        ax.set_visible(False)
    image = None
    for ax, setup in zip(axes.flat, setups):
        grid = np.full((len(PROBABILITY_GRID),) * 2, np.nan)
        for g in groups:
            if g.setup == setup and _on_grid(g):
                grid[grid_exponent(g.pair[0]), grid_exponent(g.pair[1])] = 100 * g.rate
        image = ax.imshow(grid, vmin=0, vmax=100, cmap="viridis", origin="upper")
        ax.set_facecolor("0.85")
        ax.set_title(f"N = {setup.n_robots}, D = {setup.prey_distance:g} m", fontsize=9)
        ax.set_xticks(GRID_EXPONENTS[::2])
        ax.set_yticks(GRID_EXPONENTS[::2])
        ax.set_xlabel(f"x of {PC} = 2^-x", fontsize=8)
        ax.set_ylabel(f"x of {PE} = 2^-x", fontsize=8)
    fig.colorbar(image, ax=axes.ravel().tolist(), label="success rate (%)", shrink=0.8)
    fig.suptitle("Success rate over the probability grid (grey: not run)")
    return save(fig, out, "success_heatmaps")


def _on_grid(g: Group) -> bool:
    return g.pair is not None and grid_exponent(g.pair[0]) is not None and grid_exponent(g.pair[1]) is not None


def fig6_exploration(series: dict[tuple[float, float], dict[float, dict[str, list[float]]]], out: Path,
                     notes: dict[tuple[float, float], str]) -> list[Path]:
    """Fig. 6: exploration rate (%) and longest chain (m) at each instant, box plots, one column per set."""
    if not series:
        return []
    pairs = sorted(series, key=lambda p: (-p[0], -p[1]))
    fig, axes = plt.subplots(2, len(pairs), figsize=(2.9 * len(pairs) + 1, 6.8), sharey="row", squeeze=False)
    fig.subplots_adjust(hspace=0.3)
    for col, pair in enumerate(pairs):
        instants = sorted(series[pair])
        labels = [f"{t / 1000:g}" for t in instants]
        for row, (measure, scale) in enumerate(((EXPLORATION, 100.0), (REACH, 1.0))):
            ax = axes[row][col]
            ax.boxplot([np.asarray(series[pair][t][measure]) * scale for t in instants], tick_labels=labels,
                       widths=0.6, flierprops={"markersize": 2})
            ax.tick_params(axis="x", labelsize=7, rotation=90)
            if row == 1:
                ax.set_xlabel("time (1,000 s)")
            ax.grid(axis="y", alpha=0.3)
        title = f"{PE} = {prob_label(pair[0])}\n{PC} = {prob_label(pair[1])}"
        axes[0][col].set_title(title + (f"\n{notes[pair]}" if pair in notes else ""), fontsize=8)
    axes[0][0].set_ylabel("(a) exploration rate (%)")
    axes[1][0].set_ylabel("(b) longest chain, reach (m)")
    fig.suptitle("Fig. 6: no prey, N = 10: exploration rate and longest chain over time")
    return save(fig, out, "fig6_exploration")


def fig7_completion(groups: list[Group], out: Path) -> list[Path]:
    """Fig. 7: completion time of the best pair per setup by group size, and normalised (x N) by distance."""
    best = [b[0] for s in prey_setups(groups) if (b := best_groups(groups, s, 1)) and b[0].completion_times]
    if not best:
        return []
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(max(12.0, 0.8 * len(best) * 2), 5.0))
    fig.subplots_adjust(wspace=0.3)
    by_size = sorted(best, key=lambda g: (g.setup.n_robots, g.setup.prey_distance))
    _grouped_boxes(ax_a, by_size, [list(g.completion_times) for g in by_size], "n_robots")
    ax_a.set_ylabel("completion time (s)")
    ax_a.set_title("(a) by group size N; boxes labelled by D (m)", pad=18)
    by_distance = sorted(best, key=lambda g: (g.setup.prey_distance, g.setup.n_robots))
    _grouped_boxes(ax_b, by_distance, [[t * g.setup.n_robots for t in g.completion_times] for g in by_distance],
                   "prey_distance")
    ax_b.set_ylabel("normalised completion time (robot·s)")
    ax_b.set_title("(b) by prey distance D; boxes labelled by N", pad=18)
    fig.suptitle("Fig. 7: completion time of the best parameters (successful trials)", y=1.03)
    return save(fig, out, "fig7_completion")


def _grouped_boxes(ax: plt.Axes, groups: list[Group], values: list[list[float]], outer: str) -> None:
    """Box plots in runs sharing `outer` (N or D), separated by lines, the outer value written above each run."""
    inner = "prey_distance" if outer == "n_robots" else "n_robots"
    ax.boxplot(values, tick_labels=[f"{getattr(g.setup, inner):g}" for g in groups], widths=0.6,
               flierprops={"markersize": 2})
    runs: dict[float, list[int]] = defaultdict(list)
    for i, g in enumerate(groups, start=1):
        runs[getattr(g.setup, outer)].append(i)
    for value, members in runs.items():
        ax.axvline(members[-1] + 0.5, color="0.8", lw=0.8)
        name = "N" if outer == "n_robots" else "D"
        ax.text((members[0] + members[-1]) / 2, 1.01, f"{name} = {value:g}", transform=ax.get_xaxis_transform(),
                ha="center", va="bottom", fontsize=7)
    ax.set_xlabel("D (m)" if inner == "prey_distance" else "N (robots)")
    ax.grid(axis="y", alpha=0.3)
