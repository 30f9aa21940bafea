"""The arena as a pymunk world: s-bots driven by their treels, walls, nest and prey (SPEC 1).

`World` owns the physics; `WorldState` is the read-only snapshot of the true state that sensors, the path test,
the measures and the renderer read. Robots are driven by forces and torques computed from their target wheel
velocities (never by overwriting velocities, which pushes bodies into each other, SPEC 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.batch

from chainenv.config import ChainEnvConfig
from chainenv.layout import CAMERA_COLOURS, Led

COLLISION_SLOP = 0.0005  # metres; pymunk's default 0.1 assumes pixel units (SPEC 1)
PLACEMENT_MARGIN = 0.01  # clearance between bodies at the start, metres
MAX_PLACEMENT_TRIES = 100_000

_READ_FIELDS = (pymunk.batch.BodyFields.ANGLE | pymunk.batch.BodyFields.POSITION
                | pymunk.batch.BodyFields.VELOCITY | pymunk.batch.BodyFields.ANGULAR_VELOCITY)
_WRITE_FIELDS = pymunk.batch.BodyFields.FORCE | pymunk.batch.BodyFields.TORQUE


@dataclass(frozen=True)
class WorldState:
    """The true state of a world at one instant. Its arrays are read-only copies."""

    config: ChainEnvConfig
    time: float  # simulated seconds since reset
    positions: np.ndarray  # (n, 2) robot centres
    headings: np.ndarray  # (n,) radians, counter-clockwise from +x
    leds: np.ndarray  # (n,) `Led` values
    ranges: np.ndarray  # (n, 4) perception range per camera colour, in CAMERA_COLOURS order
    nest: np.ndarray  # (2,)
    prey: np.ndarray | None  # (2,), None in the no-prey mode

    @property
    def n_robots(self) -> int:
        return len(self.positions)

    def range_of(self, colour: str) -> np.ndarray:
        """Each robot's perception range for `colour`, shape (n,)."""
        return self.ranges[:, CAMERA_COLOURS.index(colour)]


def make_state(config: ChainEnvConfig, positions: np.ndarray, headings: np.ndarray, leds: np.ndarray,
               ranges: np.ndarray, prey: np.ndarray | None, time: float = 0.0) -> WorldState:
    """A `WorldState` from arrays (copied and frozen); used by `World` and for hand-placed scenes."""
    n = config.n_robots

    def frozen(name: str, a: np.ndarray | None, dtype: type, shape: tuple[int, ...]) -> np.ndarray | None:
        if a is None:
            return None
        a = np.array(a, dtype=dtype)
        if a.shape != shape or not np.all(np.isfinite(a)):
            raise ValueError(f"world state {name}: expected a finite array of shape {shape}, got shape {a.shape}")
        a.flags.writeable = False
        return a

    leds = frozen("leds", leds, np.int64, (n,))
    if np.any((leds < 0) | (leds >= len(Led))):
        raise ValueError(f"world state leds: values must be Led values 0..{len(Led) - 1}, got {leds.tolist()}")
    return WorldState(config=config, time=float(time), positions=frozen("positions", positions, np.float64, (n, 2)),
                      headings=frozen("headings", headings, np.float64, (n,)), leds=leds,
                      ranges=frozen("ranges", ranges, np.float64, (n, 4)),
                      nest=frozen("nest", np.zeros(2), np.float64, (2,)), prey=frozen("prey", prey, np.float64, (2,)))


def draw_prey_position(config: ChainEnvConfig, rng: np.random.Generator) -> np.ndarray | None:
    """Prey at distance D in a direction uniform among those that keep it fully inside the arena (SPEC 1)."""
    if not config.has_prey:
        return None
    limit = config.half_size - config.prey_radius
    for _ in range(MAX_PLACEMENT_TRIES):
        angle = rng.uniform(-math.pi, math.pi)
        prey = config.prey_distance * np.array([math.cos(angle), math.sin(angle)])
        if np.all(np.abs(prey) <= limit):
            return prey
    raise ValueError(f"config field 'prey_distance' = {config.prey_distance!r}: no direction fits the arena")


def draw_ranges(config: ChainEnvConfig, rng: np.random.Generator) -> np.ndarray:
    """Per-robot camera ranges, drawn once per episode: red U(0.70, 0.90), others U(0.35, 0.60) (paper 3)."""
    n = config.n_robots
    red = rng.uniform(config.red_range_min, config.red_range_max, size=(n, 1))
    led = rng.uniform(config.led_range_min, config.led_range_max, size=(n, 3))
    return np.hstack([red, led])


def draw_robot_poses(config: ChainEnvConfig, prey: np.ndarray | None,
                     rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Uniformly random positions and headings that overlap no robot, wall, nest or prey (SPEC 1)."""
    r = config.robot_radius
    lim = config.half_size - r - PLACEMENT_MARGIN
    obstacles = [(np.zeros(2), config.nest_radius)]
    if prey is not None:
        obstacles.append((prey, config.prey_radius))
    positions = np.empty((config.n_robots, 2))
    placed = 0
    for _ in range(MAX_PLACEMENT_TRIES):
        if placed == config.n_robots:
            break
        p = rng.uniform(-lim, lim, size=2)
        if any(np.hypot(*(p - c)) < rad + r + PLACEMENT_MARGIN for c, rad in obstacles):
            continue
        if placed and np.min(np.hypot(*(positions[:placed] - p).T)) < 2 * r + PLACEMENT_MARGIN:
            continue
        positions[placed] = p
        placed += 1
    if placed < config.n_robots:
        raise ValueError(f"config field 'n_robots' = {config.n_robots}: could not place that many robots")
    headings = rng.uniform(-math.pi, math.pi, size=config.n_robots)
    return positions, headings


class World:
    """A pymunk space with N s-bots, four walls, the nest and (optionally) the prey."""

    def __init__(self, config: ChainEnvConfig, positions: np.ndarray, headings: np.ndarray,
                 ranges: np.ndarray, prey: np.ndarray | None) -> None:
        self.config = config
        self.time = 0.0
        self.ranges = np.array(ranges, dtype=np.float64)  # (n, 4)
        self.prey = None if prey is None else np.array(prey, dtype=np.float64)  # (2,)
        self.leds = np.zeros(config.n_robots, dtype=np.int64)  # (n,)
        self.space = pymunk.Space()
        self.space.collision_slop = COLLISION_SLOP
        self._add_static_bodies()
        self._add_robots(np.asarray(positions, dtype=np.float64), np.asarray(headings, dtype=np.float64))
        self._read_buffer = pymunk.batch.Buffer()
        self._write_buffer = pymunk.batch.Buffer()
        self._forces = np.zeros((config.n_robots, 3))  # (n, fx fy torque), handed to pymunk each sub-step
        self._write_buffer.set_float_buf(self._forces.reshape(-1))
        self._read_bodies()

    @classmethod
    def random(cls, config: ChainEnvConfig, rng: np.random.Generator) -> World:
        """A world laid out from `rng`: prey direction, robot poses, perception ranges (in that order)."""
        prey = draw_prey_position(config, rng)
        positions, headings = draw_robot_poses(config, prey, rng)
        return cls(config, positions, headings, draw_ranges(config, rng), prey)

    def _add_static_bodies(self) -> None:
        c = self.config
        h = c.half_size
        wall_radius = 0.05
        corners = [(-h - wall_radius, -h - wall_radius), (h + wall_radius, -h - wall_radius),
                   (h + wall_radius, h + wall_radius), (-h - wall_radius, h + wall_radius)]
        static = self.space.static_body
        for a, b in zip(corners, corners[1:] + corners[:1]):
            self.space.add(pymunk.Segment(static, a, b, wall_radius))
        self.space.add(pymunk.Circle(static, c.nest_radius))
        if self.prey is not None:
            self.space.add(pymunk.Circle(static, c.prey_radius, offset=tuple(self.prey)))
        for shape in self.space.shapes:
            shape.friction = 0.0
            shape.elasticity = 0.0

    def _add_robots(self, positions: np.ndarray, headings: np.ndarray) -> None:
        c = self.config
        moment = pymunk.moment_for_circle(c.robot_mass, 0, c.robot_radius)
        self.bodies: list[pymunk.Body] = []
        for p, a in zip(positions, headings):
            body = pymunk.Body(c.robot_mass, moment)
            body.position = float(p[0]), float(p[1])
            body.angle = float(a)
            shape = pymunk.Circle(body, c.robot_radius)
            shape.friction = 0.0
            shape.elasticity = 0.0
            self.space.add(body, shape)
            self.bodies.append(body)

    def _read_bodies(self) -> None:
        """Refresh poses and velocities of all robots with one batch read."""
        self._read_buffer.clear()
        pymunk.batch.get_space_bodies(self.space, _READ_FIELDS, self._read_buffer)
        records = np.frombuffer(self._read_buffer.float_buf(), dtype=np.float64).reshape(-1, 6)
        records = records[: self.config.n_robots]  # the static body comes last
        self.headings = records[:, 0].copy()  # (n,)
        self.positions = records[:, 1:3].copy()  # (n, 2)
        self._velocities = records[:, 3:5].copy()  # (n, 2)
        self._spins = records[:, 5].copy()  # (n,)

    def step(self, wheels: np.ndarray, leds: np.ndarray) -> None:
        """Advance one control step. wheels: (n, 2) in [-1, 1] of max speed; leds: (n,) `Led` values."""
        c = self.config
        self.leds = np.asarray(leds, dtype=np.int64).copy()
        speed = wheels * c.max_speed  # (n, 2) treel speeds, m/s
        forward = (speed[:, 0] + speed[:, 1]) / 2  # (n,)
        target_spin = (speed[:, 1] - speed[:, 0]) / c.wheel_base  # (n,)
        dt = c.physics_dt
        moment = self.bodies[0].moment if self.bodies else 0.0
        for _ in range(c.physics_substeps):
            heading = np.stack([np.cos(self.headings), np.sin(self.headings)], axis=1)  # (n, 2)
            target_velocity = heading * forward[:, None]  # treels do not slip sideways
            self._forces[:, :2] = c.robot_mass * (target_velocity - self._velocities) / dt
            self._forces[:, 2] = moment * (target_spin - self._spins) / dt
            pymunk.batch.set_space_bodies(self.space, _WRITE_FIELDS, self._write_buffer)
            self.space.step(dt)
            self._read_bodies()
        self.time += c.control_dt

    def state(self) -> WorldState:
        """A read-only snapshot of the true state now."""
        return make_state(self.config, self.positions, self.headings, self.leds, self.ranges, self.prey, self.time)
