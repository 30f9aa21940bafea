"""Measures of SPEC 6, computed from the true world state only (never from a controller).

- Exploration rate: the share of the arena's cells (at most 5 cm square) whose centre has, at some step so far, been
  within the red (prey) perception range of a robot that shows an LED. Policy-agnostic like the path test: for the
  reference controller the lit robots are the chain members and finished robots (paper, Fig. 6a).
- Tolerant success (issue 11, declared before any validation run): the paper's "a connection to the prey kept for
  at least 100 s" with breaks of the path of at most `TOLERATED_BREAK` ignored; the strict test of the env
  (a path at every control step) stays the default, and every result is reported under both.
- Longest chain: robots and reach (metres from the nest centre to its farthest member) of the longest nest-rooted
  chain, and the number of chains leaving the nest, all from `chainenv.analyse_chains`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chainenv import ChainAnalysis, ChainEnvConfig, Led, WorldState
from chainenv.env import SUCCESS_TOLERANCE

MAX_CELL_SIZE = 0.05  # metres (SPEC 6)
TOLERATED_BREAK = 1.0  # seconds without a path that the tolerant path test ignores (8 control steps)


class ExplorationGrid:
    """Cells of the arena explored so far; `update` runs every control step, so it is vectorised over lit robots.

    Each lit robot tests only the square window of cells around it that holds its red-range disc (one numpy
    operation for all robots), then ORs it into the grid as a slice. The grid carries a margin as wide as the
    largest window, so windows at the walls need no clipping; `explored` is the arena part of it.
    """

    def __init__(self, config: ChainEnvConfig, max_cell_size: float = MAX_CELL_SIZE) -> None:
        self.cells_per_side = math.ceil(config.arena_size / max_cell_size - 1e-9)
        self.cell_size = config.arena_size / self.cells_per_side
        self._origin = -config.half_size
        self._margin = 0
        self._padded = np.zeros((self.cells_per_side, self.cells_per_side), dtype=bool)  # [ix, iy] plus margins
        self._fit_margin(config.red_range_max)

    def _fit_margin(self, radius: float) -> None:
        """Grow the margin (and the window offsets) to hold a disc of `radius` around any arena cell."""
        margin = math.ceil(radius / self.cell_size) + 1
        if margin <= self._margin:
            return
        grown = np.zeros((self.cells_per_side + 2 * margin,) * 2, dtype=bool)
        grown[margin:-margin, margin:-margin] = self.explored
        self._padded, self._margin = grown, margin
        self._offsets = np.arange(-margin, margin + 1)  # (w,)
        # centres of the padded grid's cells, x and y alike
        self._centres = self._origin + (np.arange(len(grown)) - margin + 0.5) * self.cell_size

    @property
    def explored(self) -> np.ndarray:
        """(m, m) boolean, [ix, iy]: the arena's cells explored so far."""
        m = self._margin
        return self._padded[m:len(self._padded) - m, m:len(self._padded) - m]

    def update(self, state: WorldState) -> None:
        """Mark the cells within the red range of every robot that shows an LED now."""
        lit = state.leds != Led.OFF
        if not lit.any():
            return
        positions = state.positions[lit]  # (k, 2)
        radii = state.range_of("red")[lit]  # (k,)
        self._fit_margin(float(radii.max()))
        home = np.floor((positions - self._origin) / self.cell_size).astype(np.int64) + self._margin  # (k, 2)
        home = np.clip(home, self._margin, self._margin + self.cells_per_side - 1)
        ix = home[:, 0, None] + self._offsets  # (k, w)
        iy = home[:, 1, None] + self._offsets  # (k, w)
        dx = self._centres[ix] - positions[:, 0, None]  # (k, w)
        dy = self._centres[iy] - positions[:, 1, None]  # (k, w)
        inside = dx[:, :, None] ** 2 + dy[:, None, :] ** 2 <= radii[:, None, None] ** 2  # (k, w, w)
        w = len(self._offsets)
        for (x0, y0), window in zip(np.stack([ix[:, 0], iy[:, 0]], axis=1).tolist(), inside):
            self._padded[x0:x0 + w, y0:y0 + w] |= window

    @property
    def explored_area(self) -> float:
        """Square metres explored."""
        return float(np.count_nonzero(self.explored)) * self.cell_size**2

    @property
    def rate(self) -> float:
        """Share of the arena explored, in [0, 1]."""
        return float(np.count_nonzero(self.explored)) / self.explored.size


@dataclass(frozen=True)
class ChainMeasures:
    """The longest nest-rooted chain and the number of chains at one instant (Fig. 6b)."""

    robots: int
    reach: float  # metres from the nest centre to the chain's farthest member
    n_chains: int


def chain_measures(analysis: ChainAnalysis) -> ChainMeasures:
    """Longest chain (robots, metres) and chain count from the env's path analysis."""
    return ChainMeasures(robots=len(analysis.longest_chain), reach=float(analysis.longest_chain_reach),
                         n_chains=analysis.n_chains)


def behaviour_counts(behaviours: np.ndarray | None, n_kinds: int = 4) -> tuple[int, ...] | None:
    """Robots per policy-reported behaviour (search, explore, chain, finished); None if the policy reports none."""
    if behaviours is None:
        return None
    values = np.asarray(behaviours, dtype=np.int64).reshape(-1)
    if np.any((values < 0) | (values >= n_kinds)):
        raise ValueError(f"policy-reported behaviours must lie in 0..{n_kinds - 1}, got {sorted(set(values.tolist()))}")
    return tuple(int(c) for c in np.bincount(values, minlength=n_kinds))


class TolerantHold:
    """The tolerant path test: `completion_time` is set once some path has held `success_hold_time`, counting
    stretches without a path of at most `tolerated_break` seconds as held. With `tolerated_break=0` it is the
    env's strict test."""

    def __init__(self, config: ChainEnvConfig, tolerated_break: float = TOLERATED_BREAK) -> None:
        self.required = config.success_hold_time - SUCCESS_TOLERANCE  # seconds from a hold's start to success
        self.longest_step = tolerated_break + config.control_dt + SUCCESS_TOLERANCE  # from one path step to the next
        self._since: float | None = None
        self._last = -math.inf
        self.completion_time: float | None = None

    def update(self, time: float, has_path: bool) -> None:
        """Feed the state of one control step (times in increasing order)."""
        if self.completion_time is not None or not has_path:
            return
        if self._since is None or time - self._last > self.longest_step:
            self._since = time
        self._last = time
        if time - self._since >= self.required:
            self.completion_time = self._since
