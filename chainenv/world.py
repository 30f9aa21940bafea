"""The arena as a pymunk world: s-bots driven by their treels, walls, nest and prey (SPEC 1).

`World` owns the physics; `WorldState` is the read-only snapshot of the true state that sensors, the path test,
the measures and the renderer read. Robots are driven by forces and torques computed from their target wheel
velocities (never by overwriting velocities, which pushes bodies into each other, SPEC 1).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.batch

from chainenv import kernels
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
    velocities: np.ndarray  # (n, 2) robot centre velocities, m/s
    spins: np.ndarray  # (n,) angular velocities, rad/s, counter-clockwise positive

    @property
    def n_robots(self) -> int:
        return len(self.positions)

    def range_of(self, colour: str) -> np.ndarray:
        """Each robot's perception range for `colour`, shape (n,)."""
        return self.ranges[:, CAMERA_COLOURS.index(colour)]


def make_state(config: ChainEnvConfig, positions: np.ndarray, headings: np.ndarray, leds: np.ndarray,
               ranges: np.ndarray, prey: np.ndarray | None, time: float = 0.0, *,
               velocities: np.ndarray | None = None, spins: np.ndarray | None = None) -> WorldState:
    """A `WorldState` from arrays (copied and frozen); used by `World` and for hand-placed scenes.

    Velocities and spins default to zero: a placed scene starts at rest.
    """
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
                      nest=frozen("nest", np.zeros(2), np.float64, (2,)), prey=frozen("prey", prey, np.float64, (2,)),
                      velocities=frozen("velocities", np.zeros((n, 2)) if velocities is None else velocities,
                                        np.float64, (n, 2)),
                      spins=frozen("spins", np.zeros(n) if spins is None else spins, np.float64, (n,)))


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


def range_bounds(config: ChainEnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """Low and high of the per-robot camera ranges, each (4,) in CAMERA_COLOURS order: red, then the LED colours."""
    red = np.array([colour == "red" for colour in CAMERA_COLOURS])
    return (np.where(red, config.red_range_min, config.led_range_min),
            np.where(red, config.red_range_max, config.led_range_max))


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
        self.leds = _frozen(np.zeros(config.n_robots, dtype=np.int64))  # (n,)
        self._leds_valid = True
        self.space = pymunk.Space()
        self.space.collision_slop = COLLISION_SLOP
        self._add_static_bodies()
        self._add_robots(np.asarray(positions, dtype=np.float64), np.asarray(headings, dtype=np.float64))
        self._read_buffer = pymunk.batch.Buffer()
        self._write_buffer = pymunk.batch.Buffer()
        self._forces = np.zeros((config.n_robots, 3))  # (n, fx fy torque), handed to pymunk each sub-step
        _free_batch_buffers_with(self, self._read_buffer, self._write_buffer)  # before set_float_buf
        self._write_buffer.set_float_buf(self._forces.reshape(-1))
        self._records = np.zeros((config.n_robots, 6))  # (n, angle x y vx vy spin) as last read from pymunk
        self._moment = self.bodies[0].moment if self.bodies else 0.0
        # Episode constants, frozen once and shared by every snapshot.
        self._frozen_ranges = _frozen(self.ranges)
        self._frozen_prey = None if self.prey is None else _frozen(self.prey)
        self._frozen_nest = _frozen(np.zeros(2))
        self._read_bodies()
        self._publish()
        self._direct = _DirectBatch.create(self.space, self._read_buffer, self._write_buffer, config.n_robots)
        make_state(config, self.positions, self.headings, self.leds, self.ranges, self.prey)  # validates the inputs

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
        """Refresh poses and velocities of all robots with one batch read (the static body's record comes last)."""
        self._read_buffer.clear()
        pymunk.batch.get_space_bodies(self.space, _READ_FIELDS, self._read_buffer)
        flat = np.frombuffer(self._read_buffer.float_buf(), dtype=np.float64)
        self._records[:] = flat.reshape(-1, 6)[: self.config.n_robots]

    def _publish(self) -> None:
        """Expose the last read as fresh read-only arrays (never written again, so snapshots can share them)."""
        self._finite = kernels.all_finite(self._records)
        self.headings = _frozen(self._records[:, 0])  # (n,)
        self.positions = _frozen(self._records[:, 1:3])  # (n, 2)
        self.velocities = _frozen(self._records[:, 3:5])  # (n, 2)
        self.spins = _frozen(self._records[:, 5])  # (n,)

    def step(self, wheels: np.ndarray, leds: np.ndarray) -> None:
        """Advance one control step. wheels: (n, 2) in [-1, 1] of max speed; leds: (n,) `Led` values.

        Each sub-step applies, per robot, force = mass * (v_target - v) / dt along the heading and torque =
        moment * (spin_target - spin) / dt (`kernels.drive_forces`), then steps pymunk and reads all bodies back.
        """
        c = self.config
        self.leds = _frozen(np.asarray(leds, dtype=np.int64))  # replaced every step, never written: shareable
        self._leds_valid = self.leds.ndim == 1 and kernels.all_within(self.leds, 0, len(Led))
        speed = wheels * c.max_speed  # (n, 2) treel speeds, m/s
        forward = (speed[:, 0] + speed[:, 1]) / 2  # (n,) treels do not slip sideways
        target_spin = (speed[:, 1] - speed[:, 0]) / c.wheel_base  # (n,)
        drive = (self._records, forward, target_spin, c.robot_mass, self._moment, c.physics_dt, self._forces)
        if self._direct is not None and self._direct.usable(self.space):
            self._direct.substeps(c.physics_substeps, c.physics_dt, drive, self._records)
        else:
            for _ in range(c.physics_substeps):
                kernels.drive_forces(*drive)
                pymunk.batch.set_space_bodies(self.space, _WRITE_FIELDS, self._write_buffer)
                self.space.step(c.physics_dt)
                self._read_bodies()
        self._publish()
        self.time += c.control_dt

    def state(self) -> WorldState:
        """A read-only snapshot of the true state now."""
        leds = self.leds
        if not (self._finite and self._leds_valid and leds.shape == (self.config.n_robots,)):
            # let the validating constructor say what is wrong
            return make_state(self.config, self.positions, self.headings, leds, self.ranges, self.prey, self.time,
                              velocities=self.velocities, spins=self.spins)
        return WorldState(config=self.config, time=float(self.time), positions=self.positions,
                          headings=self.headings, leds=leds, ranges=self._frozen_ranges, nest=self._frozen_nest,
                          prey=self._frozen_prey, velocities=self.velocities, spins=self.spins)


def _frozen(a: np.ndarray) -> np.ndarray:
    """A read-only contiguous copy."""
    a = np.array(a, dtype=np.float64 if a.dtype.kind == "f" else a.dtype)
    a.flags.writeable = False
    return a


def _free_batch_buffers_with(owner: object, read_buffer: pymunk.batch.Buffer,
                             write_buffer: pymunk.batch.Buffer) -> None:
    """Free the C arrays of the world's two pymunk.batch Buffers when `owner` is collected.

    pymunk 7.4's Buffer never frees them (no finalizer), which leaks about 2 MB per 1,000 resets. Call this before
    `write_buffer.set_float_buf`: the write buffer's own C array is kept here and handed back to it for freeing
    (its float array then points at numpy memory); the read buffer's array is freed where it is at the time (pymunk
    reallocates it as it grows). Skipped where pymunk's internals differ, or where pymunk frees them itself.
    """
    if hasattr(pymunk.batch.Buffer, "__del__"):
        return
    try:
        from pymunk._chipmunk import lib

        free_floats, free_ints = lib.pmFloatArrayFree, lib.pmIntArrayFree
        read_floats, read_ints = read_buffer._float_arr, read_buffer._int_arr
        write_floats, write_ints = write_buffer._float_arr, write_buffer._int_arr
        own_write_floats = write_floats.arr
    except (ImportError, AttributeError):
        return

    def free() -> None:
        write_floats.arr = own_write_floats
        for floats, ints in ((read_floats, read_ints), (write_floats, write_ints)):
            free_floats(floats)
            free_ints(ints)

    weakref.finalize(owner, free)


class _DirectBatch:
    """The sub-step loop through pymunk's own C functions, without the per-call Python work of
    `pymunk.batch.set_space_bodies` / `get_space_bodies` and `Space.step` (cffi structs are built once here).

    The same C calls in the same order as the public path, so the physics is identical; it is used only while the
    space has nothing the public `Space.step` would do besides `cpSpaceStep` (no bodies to check, nothing to add or
    remove later, no post-step callbacks, not threaded). Where pymunk's internals differ, `create` returns None
    and the world uses the public path.
    """

    def __init__(self, space: pymunk.Space, read_buffer: pymunk.batch.Buffer, write_buffer: pymunk.batch.Buffer,
                 n_robots: int) -> None:
        from pymunk._chipmunk import ffi, lib

        self._each_body = lib.cpSpaceEachBody
        self._step = lib.cpSpaceStep
        self._memmove = ffi.memmove
        self._space = space._space
        self._get_fn = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        self._set_fn = ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched")
        self._read_array = read_buffer._float_arr
        self._write_array = write_buffer._float_arr
        self._get_data = ffi.new("pmBatchedData *")
        self._get_data.fields = _READ_FIELDS.value
        self._get_data.floatArray = read_buffer._float_arr
        self._get_data.intArray = read_buffer._int_arr
        self._set_data = ffi.new("pmBatchedData *")
        self._set_data.fields = _WRITE_FIELDS.value
        self._set_data.floatArray = write_buffer._float_arr
        self._set_data.intArray = write_buffer._int_arr
        self._read_floats = 6 * (len(space.bodies) + 1)  # every body and the static body, 6 fields each
        self._n_bytes = 6 * 8 * n_robots  # the robots' records come first

    @classmethod
    def create(cls, space: pymunk.Space, read_buffer: pymunk.batch.Buffer, write_buffer: pymunk.batch.Buffer,
               n_robots: int) -> _DirectBatch | None:
        try:
            direct = cls(space, read_buffer, write_buffer, n_robots)
            direct.usable(space)
        except (ImportError, AttributeError, TypeError):
            return None
        return direct

    @staticmethod
    def usable(space: pymunk.Space) -> bool:
        return not (space.threaded or space._bodies_to_check or space._add_later or space._remove_later
                    or space._post_step_callbacks or space._locked)

    def substeps(self, count: int, dt: float, drive: tuple, records: np.ndarray) -> None:
        """`count` sub-steps: forces from `drive` (the arguments of `kernels.drive_forces`), set, step, read."""
        each_body, step, memmove = self._each_body, self._step, self._memmove
        space, read_array, write_array = self._space, self._read_array, self._write_array
        get_fn, get_data, set_fn, set_data = self._get_fn, self._get_data, self._set_fn, self._set_data
        write_floats = write_array.num
        drive_forces = kernels.drive_forces
        for _ in range(count):
            drive_forces(*drive)
            write_array.num = 0  # as set_space_bodies: iterate the force buffer from its start
            each_body(space, set_fn, set_data)
            write_array.num = write_floats
            step(space, dt)
            read_array.num = 0  # as Buffer.clear() before get_space_bodies
            each_body(space, get_fn, get_data)
            memmove(records, read_array.arr, self._n_bytes)
        if read_array.num != self._read_floats:
            raise RuntimeError(f"pymunk batch read {read_array.num} floats, expected {self._read_floats}")
