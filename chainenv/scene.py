"""Hand-placed starts: `Scene` and its check against the config, so that a placed world is one `World.random` could
have drawn (docs/model.md, "Hand-placed scenes").

Rules, each refused with a ValueError naming the field: arrays of the right shape and finite; every robot fully
inside the arena and overlapping no other robot, the nest or the prey (touching is allowed); a prey exactly when the
config has one (`prey_distance` not None), fully inside the arena at the config's distance from the nest (the reward
and the measures read D from the config); perception ranges within the config's draw bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chainenv.config import ChainEnvConfig
from chainenv.layout import CAMERA_COLOURS
from chainenv.world import range_bounds

PLACEMENT_TOLERANCE = 1e-9  # metres; absorbs float rounding in touching placements
PREY_DISTANCE_TOLERANCE = 1e-6  # metres between the placed prey's distance from the nest and prey_distance


@dataclass(frozen=True)
class Scene:
    """A hand-placed start, passed as `reset(options={"scene": Scene(...)})`; ranges default to random draws."""

    positions: np.ndarray  # (n, 2)
    headings: np.ndarray  # (n,)
    prey: np.ndarray | None = None  # (2,); required when the config has a prey, None when it has none
    ranges: np.ndarray | None = None  # (n, 4), in CAMERA_COLOURS order


def _array(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """`value` as a finite float64 array of `shape`, or a ValueError naming the scene field."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (ValueError, TypeError):
        raise ValueError(f"scene {name}: expected a finite array of shape {shape}, got {value!r}") from None
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"scene {name}: expected a finite array of shape {shape}, got shape {a.shape}")
    return a


def check_scene(scene: Scene, config: ChainEnvConfig, ranges: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Validate `scene` against `config`; returns positions (n, 2), headings (n,), ranges (n, 4), prey (2,) | None.

    `ranges` stands in for the scene's when it gives none (the env's random draw).
    """
    n = config.n_robots
    positions = _array("positions", scene.positions, (n, 2))
    headings = _array("headings", scene.headings, (n,))
    ranges = _array("ranges", scene.ranges if scene.ranges is not None else ranges, (n, len(CAMERA_COLOURS)))
    prey = _check_prey(scene.prey, config)
    _check_robots(positions, prey, config)
    _check_ranges(ranges, config)
    return positions, headings, ranges, prey


def _check_prey(value: object, config: ChainEnvConfig) -> np.ndarray | None:
    if not config.has_prey:
        if value is not None:
            raise ValueError("scene prey: the config has prey_distance = None (no prey); pass prey=None or set "
                             "prey_distance")
        return None
    if value is None:
        raise ValueError(f"scene prey: missing; the config has a prey at prey_distance = {config.prey_distance!r}")
    prey = _array("prey", value, (2,))
    limit = config.half_size - config.prey_radius
    if np.any(np.abs(prey) > limit + PLACEMENT_TOLERANCE):
        raise ValueError(f"scene prey: {prey.tolist()} is not fully inside the {config.arena_size:g} m arena "
                         f"(|x|, |y| <= {limit:g})")
    distance = float(np.hypot(*prey))
    if abs(distance - config.prey_distance) > PREY_DISTANCE_TOLERANCE:
        raise ValueError(f"scene prey: {prey.tolist()} lies {distance:.6g} m from the nest, but the config has "
                         f"prey_distance = {config.prey_distance!r}")
    return prey


def _check_robots(positions: np.ndarray, prey: np.ndarray | None, config: ChainEnvConfig) -> None:
    r = config.robot_radius
    limit = config.half_size - r
    outside = np.flatnonzero(np.any(np.abs(positions) > limit + PLACEMENT_TOLERANCE, axis=1))
    if len(outside):
        i = int(outside[0])
        raise ValueError(f"scene positions: robot {i} at {positions[i].tolist()} is not fully inside the "
                         f"{config.arena_size:g} m arena (|x|, |y| <= {limit:g})")
    obstacles = [("the nest", np.zeros(2), config.nest_radius)]
    if prey is not None:
        obstacles.append(("the prey", prey, config.prey_radius))
    for what, centre, radius in obstacles:
        hit = np.flatnonzero(np.hypot(*(positions - centre).T) < r + radius - PLACEMENT_TOLERANCE)
        if len(hit):
            i = int(hit[0])
            raise ValueError(f"scene positions: robot {i} at {positions[i].tolist()} overlaps {what}")
    gaps = np.hypot(*(positions[:, None, :] - positions[None, :, :]).transpose(2, 0, 1))  # (n, n)
    gaps[np.diag_indices(len(positions))] = np.inf
    i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
    if gaps[i, j] < 2 * r - PLACEMENT_TOLERANCE:
        i, j = sorted((int(i), int(j)))
        raise ValueError(f"scene positions: robots {i} and {j} overlap ({gaps[i, j]:.4g} m apart, "
                         f"robot_diameter = {config.robot_diameter!r})")


def _check_ranges(ranges: np.ndarray, config: ChainEnvConfig) -> None:
    low, high = range_bounds(config)
    bad = np.argwhere((ranges < low) | (ranges > high))
    if len(bad):
        i, k = (int(v) for v in bad[0])
        colour = CAMERA_COLOURS[k]
        fields = "red_range_min/max" if colour == "red" else "led_range_min/max"
        raise ValueError(f"scene ranges: robot {i}'s {colour} range {float(ranges[i, k])!r} lies outside the "
                         f"config's [{float(low[k])!r}, {float(high[k])!r}] ({fields})")
