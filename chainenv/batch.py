"""B independent envs of one shape (same N and sensor settings) stepped in compiled code (`batch_kernels`).

`BatchWorld` holds every env's state as batch arrays (`arrays`, in `batch_kernels.WORLD_FIELDS` order) and lays
out an env from its seed exactly as `ChainEnv.reset(seed=...)` does (the same prey, poses and camera ranges), with
its own per-env noise stream, so a slot's run depends on its seed alone, never on its neighbours, the batch size or
the order. Each env may have its own prey distance. Physics is the engine's own contact model, validated against
pymunk (docs/engine-validation.md); the PettingZoo env keeps pymunk as the physics of record.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from chainenv import batch_kernels as bk
from chainenv.config import ChainEnvConfig
from chainenv.env import SUCCESS_TOLERANCE
from chainenv.layout import CAMERA_COLOURS
from chainenv.sensors import _ir_offsets, layout_for, observation_bounds
from chainenv.world import COLLISION_SLOP, draw_prey_position, draw_ranges, draw_robot_poses

NOISE_STREAM = 0xB47C  # separates the engine's sensor-noise stream from other streams of the same seed
SOLVER_ITERATIONS = 40
"""Most Gauss-Seidel passes per sub-step (pymunk: 10 one-way passes). With up to 40 passes of alternating direction
the overlap in crowds of 50-100 robots pushed together is no worse than pymunk's (docs/engine-validation.md)."""
NEIGHBOUR_MARGIN = 0.06
"""Metres beyond contact within which robot pairs are listed as neighbours once per control step; the lists are
rebuilt whenever some robot has moved half of it (a robot moves at most 0.024 m per control step at full speed)."""
SOLVER_TOLERANCE = 1e-9
"""N s: a pass in which no contact impulse changes by more than this ends the solver (converged; impulses at full
speed are about 0.1 N s)."""


def check_seed(seed: int) -> None:
    """Refuse a seed that is not a non-negative int, naming it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")


def stream_state(seed: int, stream: int) -> np.ndarray:
    """A xoshiro256** state (4,) uint64 for (seed, stream), from numpy's SeedSequence."""
    check_seed(seed)
    return np.random.SeedSequence([int(seed), stream]).generate_state(4, dtype=np.uint64)


def physics_params(config: ChainEnvConfig) -> np.ndarray:
    """The float64 parameter array of `batch_kernels` (`PARAM_NAMES` order) for `config`."""
    space = pymunk.Space()  # pymunk's collision bias: the engine corrects overlap at its rate
    values = {"mass": config.robot_mass, "moment": pymunk.moment_for_circle(config.robot_mass, 0, config.robot_radius),
              "physics_dt": config.physics_dt, "substeps": config.physics_substeps, "control_dt": config.control_dt,
              "robot_radius": config.robot_radius, "nest_radius": config.nest_radius,
              "prey_radius": config.prey_radius, "half_size": config.half_size, "max_speed": config.max_speed,
              "wheel_base": config.wheel_base, "ir_range": config.ir_range, "ir_noise": config.ir_noise,
              "bearing_noise": config.camera_bearing_noise, "distance_noise": config.camera_distance_noise,
              "precise": config.camera_precise_distance, "coarse_bin": config.camera_coarse_bin,
              "slop": COLLISION_SLOP, "bias_coef": 1.0 - math.pow(space.collision_bias, config.physics_dt),
              "iterations": SOLVER_ITERATIONS, "solver_tolerance": SOLVER_TOLERANCE,
              "neighbour_margin": NEIGHBOUR_MARGIN, "path_prey_gap": config.path_prey_gap,
              "hold_time": config.success_hold_time, "success_tolerance": SUCCESS_TOLERANCE}
    return np.array([float(values[name]) for name in bk.PARAM_NAMES])


class BatchWorld:
    """`size` envs of `config`'s shape; `reset_slot` lays one out, the kernels step them."""

    def __init__(self, config: ChainEnvConfig, size: int) -> None:
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise ValueError(f"batch size must be a positive int, got {size!r}")
        n, n_ir, k = config.n_robots, config.ir_count, config.blobs_per_colour
        self.config = config
        self.size = size
        self.layout = layout_for(config)
        self.params = physics_params(config)
        self.ir_offsets = _ir_offsets(n_ir)
        self.high = observation_bounds(config)[1]
        self._configs: dict[float | None, ChainEnvConfig] = {}
        shapes = {"positions": ((size, n, 2), np.float64), "headings": ((size, n), np.float64),
                  "velocities": ((size, n, 2), np.float64), "spins": ((size, n), np.float64),
                  "bias_velocities": ((size, n, 2), np.float64), "ranges": ((size, n, 4), np.float64),
                  "prey": ((size, 2), np.float64), "has_prey": ((size,), np.bool_), "leds": ((size, n), np.int64),
                  "impulses": ((size, n, n + bk.N_STATIC), np.float64),
                  "contacts": ((size, bk.CONTACTS_PER_ROBOT * n, 2), np.int64), "n_contacts": ((size,), np.int64),
                  "rng": ((size, 4), np.uint64), "time": ((size,), np.float64), "steps": ((size,), np.int64),
                  "path_since": ((size,), np.float64), "first_path_time": ((size,), np.float64),
                  "completion_time": ((size,), np.float64), "path": ((size, n), np.int64),
                  "path_length": ((size,), np.int64), "depths": ((size, n), np.int64),
                  "parents": ((size, n), np.int64), "nest_distance": ((size, n), np.float64),
                  "longest_end": ((size,), np.int64)}
        self.arrays = tuple(np.zeros(*shapes[name]) for name in bk.WORLD_FIELDS)
        self.obs = np.zeros((size, n, self.layout.size), dtype=np.float32)
        n_colours = len(CAMERA_COLOURS)
        self.sense = (np.zeros((n, n_ir)), np.zeros(n_colours, dtype=np.int64), np.zeros((n, n_colours, k)),
                      np.zeros((n, n_colours, k)), np.zeros((n, n_colours, k), dtype=np.int64),
                      np.zeros((n, n_colours, k)), np.zeros((n, n_colours, k)), np.zeros(n * (n_ir + 2 * (n + 2))),
                      np.zeros(n * (n_ir + 2 * n_colours * k), dtype=np.int64),
                      np.stack([np.cos(self.ir_offsets), np.sin(self.ir_offsets)], axis=1))
        self.physics = (np.zeros((bk.CONTACTS_PER_ROBOT * n, 8)), np.zeros((n, 8)), np.zeros(n), np.zeros(n),
                        np.zeros((n, n), dtype=np.int64), np.zeros(n, dtype=np.int64), np.zeros((n, 2)))

    def field(self, name: str) -> np.ndarray:
        """The batch array of a `WORLD_FIELDS` entry (a view: writing to it changes the world)."""
        return self.arrays[bk.WORLD_FIELDS.index(name)]

    def config_for(self, prey_distance: float | None) -> ChainEnvConfig:
        """The config of an env of this batch with prey distance D (validated once per D)."""
        if prey_distance not in self._configs:
            self._configs[prey_distance] = self.config.replace(prey_distance=prey_distance)
        return self._configs[prey_distance]

    def reset_slot(self, b: int, seed: int, prey_distance: float | None) -> None:
        """Lay env b out as `ChainEnv.reset(seed=seed)` does for D = prey_distance; seed its noise stream."""
        noise = stream_state(seed, NOISE_STREAM)
        layout_rng, _ = np.random.default_rng(seed).spawn(2)  # ChainEnv.reset: layout, then its own noise
        self.lay_out(b, layout_rng, prey_distance, noise)

    def lay_out(self, b: int, layout_rng: np.random.Generator, prey_distance: float | None,
                noise: np.ndarray) -> None:
        """Lay env b out from a layout stream as `ChainEnv.reset` does from its own (prey, poses, ranges, in
        `World.random`'s order), with noise stream `noise`."""
        config = self.config_for(prey_distance)
        prey = draw_prey_position(config, layout_rng)
        positions, headings = draw_robot_poses(config, prey, layout_rng)
        ranges = draw_ranges(config, layout_rng)
        self.place(b, positions, headings, ranges, prey, noise)

    def place(self, b: int, positions: np.ndarray, headings: np.ndarray, ranges: np.ndarray,
              prey: np.ndarray | None, noise: np.ndarray) -> None:
        """Put env b in a given start state (robots at rest, LEDs off, clock at 0) with noise stream `noise`."""
        n = self.config.n_robots
        for name, value, shape in (("positions", positions, (n, 2)), ("headings", headings, (n,)),
                                   ("ranges", ranges, (n, 4)), ("prey", prey, (2,))):
            if value is not None and (np.shape(value) != shape or not np.all(np.isfinite(value))):
                raise ValueError(f"slot {b} {name}: expected a finite array of shape {shape} (this batch holds "
                                 f"N = {n} robots per env), got shape {np.shape(value)}")
        f = self.field
        f("positions")[b] = positions
        f("headings")[b] = headings
        f("ranges")[b] = ranges
        f("has_prey")[b] = prey is not None
        f("prey")[b] = (0.0, 0.0) if prey is None else prey
        f("rng")[b] = noise
        for name in ("velocities", "spins", "bias_velocities", "leds", "impulses", "n_contacts", "time", "steps",
                     "path_length", "depths"):
            f(name)[b] = 0
        for name in ("path_since", "first_path_time", "completion_time"):
            f(name)[b] = np.nan
        f("parents")[b] = -1
        f("longest_end")[b] = -1

    def step_physics(self, wheels: np.ndarray, active: np.ndarray | None = None) -> None:
        """One control step of physics for every (active) env: wheels (B, n, 2) in [-1, 1]."""
        active = np.ones(self.size, dtype=np.bool_) if active is None else np.asarray(active, dtype=np.bool_)
        bk.physics_all(self.arrays, active, np.ascontiguousarray(wheels, dtype=np.float64), self.params,
                       self.physics)
