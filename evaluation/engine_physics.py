"""Scenes that compare the compiled engine's physics with pymunk's (`chainenv.World`) on the same starts.

- `free_motion`: robots driving curves that never touch anything; the trajectories must agree to rounding.
- `crowd`: robots all steered at one point (a corner or the nest) until they jam; the overlap depths and whether a
  robot ever leaves the arena are compared.
Used by tests/test_batch.py and by the validation report (`evaluation.engine_validation`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import chainenv
from chainenv.batch import BatchWorld
from chainenv.world import World, draw_ranges, draw_robot_poses

FREE_SPACING = 0.8  # metres between the free-motion robots' circle centres (each circle's radius is under 0.3)


def free_motion(n_robots: int, steps: int, seed: int) -> tuple[float, float]:
    """Largest position (m) and heading (rad) difference between pymunk and the engine over `steps` control steps
    of robots on contact-free curves (wheel commands redrawn every 50 steps, forward 0.05-0.1 m/s)."""
    config = chainenv.make_config(n_robots=n_robots, prey_distance=None)
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n_robots)))
    grid = (np.arange(side) - (side - 1) / 2) * FREE_SPACING + FREE_SPACING / 2
    positions = np.array([(x, y) for x in grid for y in grid])[:n_robots]
    headings = rng.uniform(-np.pi, np.pi, n_robots)
    ranges = draw_ranges(config, rng)
    pymunk_world = World(config, positions, headings, ranges, None)
    batch = BatchWorld(config, 1)
    batch.place(0, positions, headings, ranges, None, np.ones(4, dtype=np.uint64))
    leds = np.zeros(n_robots, dtype=np.int64)
    worst_position = worst_heading = 0.0
    for step in range(steps):
        if step % 50 == 0:
            mean = rng.uniform(0.25, 0.5, (n_robots, 1))
            wheels = np.hstack([mean - 0.1, mean + 0.1]) * rng.choice([-1.0, 1.0], (n_robots, 1))
        pymunk_world.step(wheels, leds)
        batch.step_physics(wheels[None])
        worst_position = max(worst_position, float(np.abs(batch.field("positions")[0] - pymunk_world.positions).max()))
        worst_heading = max(worst_heading, float(np.abs(batch.field("headings")[0] - pymunk_world.headings).max()))
    return worst_position, worst_heading


@dataclass(frozen=True)
class CrowdRun:
    """Per control step, the deepest overlap (m) of any robot with a robot, a wall or the nest; and whether every
    robot's centre stayed inside the arena at every step."""

    overlaps: np.ndarray  # (steps,)
    inside: bool


def steer(positions: np.ndarray, headings: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Wheels (n, 2) that turn each robot towards `goal` and drive at it at full speed once facing it."""
    to_goal = goal - positions
    error = (np.arctan2(to_goal[:, 1], to_goal[:, 0]) - headings + np.pi) % (2 * np.pi) - np.pi
    turn = np.clip(error, -1.0, 1.0)
    forward = np.clip(np.cos(error), 0.0, 1.0)
    return np.clip(np.stack([forward - turn, forward + turn], axis=1), -1.0, 1.0)


def deepest_overlap(positions: np.ndarray, config: chainenv.ChainEnvConfig) -> float:
    r = config.robot_radius
    gap = np.hypot(*(positions[:, None] - positions[None]).T)
    np.fill_diagonal(gap, np.inf)
    return max(float((2 * r - gap).max()), float((np.abs(positions) + r - config.half_size).max()),
               float((r + config.nest_radius - np.hypot(*positions.T)).max()), 0.0)


def crowd(n_robots: int, goal: tuple[float, float], steps: int, seed: int) -> tuple[CrowdRun, CrowdRun]:
    """The same crowd (random start from `seed`, every robot steered at `goal`) in pymunk and in the engine."""
    config = chainenv.make_config(n_robots=n_robots, prey_distance=None)
    rng = np.random.default_rng(seed)
    positions, headings = draw_robot_poses(config, None, rng)
    ranges = draw_ranges(config, rng)
    pymunk_world = World(config, positions, headings, ranges, None)
    batch = BatchWorld(config, 1)
    batch.place(0, positions, headings, ranges, None, np.ones(4, dtype=np.uint64))
    target = np.asarray(goal, dtype=np.float64)
    leds = np.zeros(n_robots, dtype=np.int64)
    runs = []
    for world in ("pymunk", "engine"):
        overlaps = np.zeros(steps)
        inside = True
        for step in range(steps):
            if world == "pymunk":
                pymunk_world.step(steer(pymunk_world.positions, pymunk_world.headings, target), leds)
                now = pymunk_world.positions
            else:
                batch.step_physics(steer(batch.field("positions")[0], batch.field("headings")[0], target)[None])
                now = batch.field("positions")[0]
            overlaps[step] = deepest_overlap(now, config)
            inside &= bool(np.all(np.abs(now) <= config.half_size))
        runs.append(CrowdRun(overlaps, inside))
    return runs[0], runs[1]
