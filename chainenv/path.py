"""The path test (SPEC 4) and the nest-rooted chains it is built on (SPEC 6): pure functions of a `WorldState`.

A chain is a sequence r1 ... rk where r1 is within its own blue range of the nest and shows green, r(i) shows chain
colour i mod 3 (blue, green, yellow), and consecutive robots see each other in their ranges for each other's colour.
A path is a chain whose last robot is within `path_prey_gap` of the prey, surface to surface.

Chains are searched breadth first from the nest, so each robot gets the smallest chain position it can hold (its
depth); the longest chain is the one that ends at the deepest robot. This is how the paper's robots read their
position (from their previous neighbour), and it keeps the test polynomial where a longest simple path is not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chainenv import kernels
from chainenv.layout import Led, next_led
from chainenv.world import WorldState

_NO_PREY = np.zeros(2)
_NO_PREY.flags.writeable = False


@dataclass(frozen=True)
class ChainAnalysis:
    """Result of the path test on one state."""

    path: tuple[int, ...] | None  # robots of the shortest path, from the nest outward; None if there is none
    depths: np.ndarray  # (n,) chain position of each robot (1 = next to the nest), 0 if not in a nest-rooted chain
    longest_chain: tuple[int, ...]  # robots of the chain that reaches the deepest position (empty if none)
    longest_chain_reach: float  # metres from the nest centre to the farthest member of that chain

    @property
    def has_path(self) -> bool:
        return self.path is not None

    @property
    def n_chains(self) -> int:
        """Number of chains leaving the nest: robots at chain position 1."""
        return int(np.count_nonzero(self.depths == 1))


def chain_links(state: WorldState) -> np.ndarray:
    """(n, n) boolean: robot j may follow robot i in a chain (next colour, and each sees the other)."""
    leds = state.leds
    lit = leds != Led.OFF
    delta = state.positions[:, None, :] - state.positions[None, :, :]
    distance = np.hypot(delta[..., 0], delta[..., 1])  # (n, n)
    # LED values BLUE, GREEN, YELLOW are also the camera-colour indices 1, 2, 3 of `ranges`.
    i_sees_j = distance <= state.ranges[:, leds]  # [i, j]: i's range for j's colour covers j
    j_sees_i = i_sees_j.T
    next_colour = leds[None, :] == next_led(leds[:, None])
    return lit[:, None] & lit[None, :] & next_colour & i_sees_j & j_sees_i


def analyse_chains(state: WorldState) -> ChainAnalysis:
    """Breadth-first chain search from the nest; returns the path (if any), depths and the longest chain.

    The search runs in a numba kernel (`kernels.chain_search`); `analyse_chains_reference` is the same search in
    numpy, and the two give identical results (tests/test_kernels.py).
    """
    n = state.n_robots
    c = state.config
    depths = np.empty(n, dtype=np.int64)
    parents = np.empty(n, dtype=np.int64)
    nest_distance = np.empty(n)
    has_prey = state.prey is not None
    path_end, longest_end = kernels.chain_search(state.positions, state.leds, state.ranges,
                                                 state.prey if has_prey else _NO_PREY, has_prey, c.robot_radius,
                                                 c.prey_radius, c.path_prey_gap, depths, parents, nest_distance)
    path = None if path_end < 0 else _trace(parents, path_end)
    longest: tuple[int, ...] = ()
    reach = 0.0
    if longest_end >= 0:
        longest = _trace(parents, longest_end)
        reach = float(nest_distance[list(longest)].max())
    return ChainAnalysis(path=path, depths=depths, longest_chain=longest, longest_chain_reach=reach)


def analyse_chains_reference(state: WorldState) -> ChainAnalysis:
    """`analyse_chains` in plain numpy: the definition the kernel is tested against."""
    n = state.n_robots
    nest_distance = np.hypot(*(state.positions - state.nest).T) if n else np.zeros(0)
    depths = np.zeros(n, dtype=np.int64)
    parents = np.full(n, -1, dtype=np.int64)
    frontier = (state.leds == Led.GREEN) & (nest_distance <= state.range_of("blue"))
    links = chain_links(state)
    depth = 1
    while frontier.any():
        depths[frontier] = depth
        reached = links[frontier].any(axis=0) & (depths == 0)
        frontier_idx = np.flatnonzero(frontier)
        parents[reached] = frontier_idx[np.argmax(links[np.ix_(frontier_idx, np.flatnonzero(reached))], axis=0)]
        frontier = reached
        depth += 1
    in_chain = depths > 0
    path = None
    if state.prey is not None and in_chain.any():
        c = state.config
        gap = np.hypot(*(state.positions - state.prey).T) - c.robot_radius - c.prey_radius
        ends = np.flatnonzero(in_chain & (gap <= c.path_prey_gap))
        if len(ends):
            path = _trace(parents, ends[np.argmin(depths[ends])])
    longest: tuple[int, ...] = ()
    reach = 0.0
    if in_chain.any():
        # deepest robot; among equally deep ones the farthest from the nest
        candidates = np.flatnonzero(depths == depths.max())
        longest = _trace(parents, candidates[np.argmax(nest_distance[candidates])])
        reach = float(nest_distance[list(longest)].max())
    return ChainAnalysis(path=path, depths=depths, longest_chain=longest, longest_chain_reach=reach)


def find_path(state: WorldState) -> tuple[int, ...] | None:
    """The robots of a path from the nest to the prey (SPEC 4), or None."""
    return analyse_chains(state).path


def _trace(parents: np.ndarray, end: int) -> tuple[int, ...]:
    chain = [int(end)]
    links = parents.tolist()
    while links[chain[-1]] >= 0:
        chain.append(links[chain[-1]])
    return tuple(reversed(chain))
