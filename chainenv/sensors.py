"""What each robot perceives: IR proximity, camera blobs and its own LED (SPEC 2), vectorised over all robots.

Every function here is pure: it reads a `WorldState` (and a noise generator) and returns arrays. IR rays are only
intersected with bodies close enough to be hit (culled by centre distance), never with every body.

`observe` is what the env calls: numba kernels (`chainenv.kernels`) doing IR, camera and assembly in two passes.
`observe_reference` and the functions it is built from (`ir_readings`, `camera_blobs`, ...) are the plain numpy
definition of the same thing; the two agree bit for bit and draw the same noise in the same order
(tests/test_kernels.py, tests/test_speed_equivalence.py).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from chainenv import kernels
from chainenv.config import ChainEnvConfig
from chainenv.layout import (BLOB_COS, BLOB_DISTANCE, BLOB_FIELDS, BLOB_SIN, BLOB_VALID, CAMERA_COLOURS, Led,
                             ObservationLayout)
from chainenv.world import WorldState


def layout_for(config: ChainEnvConfig) -> ObservationLayout:
    """The observation layout of envs built from `config`."""
    return ObservationLayout(ir_count=config.ir_count, blobs_per_colour=config.blobs_per_colour)


def ir_directions(state: WorldState) -> np.ndarray:
    """World-frame angle of every IR sensor, shape (n, ir_count); sensor 0 looks straight ahead, then CCW."""
    offsets = 2 * np.pi * np.arange(state.config.ir_count) / state.config.ir_count
    return state.headings[:, None] + offsets[None, :]


def _circles(state: WorldState) -> tuple[np.ndarray, np.ndarray]:
    """Centres (m, 2) and radii (m,) of every round body: the robots first, then the nest and the prey."""
    c = state.config
    centres = [state.positions, state.nest[None, :]]
    radii = [np.full(state.n_robots, c.robot_radius), [c.nest_radius]]
    if state.prey is not None:
        centres.append(state.prey[None, :])
        radii.append([c.prey_radius])
    return np.vstack(centres), np.concatenate(radii)


def ir_distances(state: WorldState) -> np.ndarray:
    """Distance from each sensor (on the robot's rim) along its ray to the first body or wall, capped at ir_range.

    Shape (n, ir_count). An overlapping body reads as distance 0.
    """
    c = state.config
    r, reach = c.robot_radius, c.ir_range
    angles = ir_directions(state)
    ux, uy = np.cos(angles), np.sin(angles)  # (n, k)
    ox = state.positions[:, 0:1] + r * ux  # ray origins on the rim, (n, k)
    oy = state.positions[:, 1:2] + r * uy
    t = np.full(angles.shape, reach)
    # Walls: the inner faces lie at +-half_size.
    h = c.half_size
    with np.errstate(divide="ignore", invalid="ignore"):
        for o, u in ((ox, ux), (oy, uy)):
            hit = np.where(u > 0, (h - o) / u, np.where(u < 0, (-h - o) / u, np.inf))
            t = np.minimum(t, np.maximum(hit, 0.0))
    # Round bodies within reach of a robot: only those pairs are intersected.
    centres, radii = _circles(state)
    gap = np.linalg.norm(state.positions[:, None, :] - centres[None, :, :], axis=2)  # (n, m)
    near = gap < r + reach + radii[None, :]
    near[np.arange(state.n_robots), np.arange(state.n_robots)] = False  # a robot does not see itself
    robot_idx, body_idx = np.nonzero(near)
    if len(robot_idx):
        wx = ox[robot_idx] - centres[body_idx, 0:1]  # (pairs, k)
        wy = oy[robot_idx] - centres[body_idx, 1:2]
        b = ux[robot_idx] * wx + uy[robot_idx] * wy
        cc = wx * wx + wy * wy - radii[body_idx, None] ** 2
        disc = b * b - cc
        with np.errstate(invalid="ignore"):
            entry = -b - np.sqrt(disc)
        hit = np.where(cc <= 0, 0.0, np.where((disc >= 0) & (entry >= 0), entry, np.inf))
        np.minimum.at(t, robot_idx, hit)
    return np.minimum(t, reach)


def ir_activation(distances: np.ndarray, reach: float) -> np.ndarray:
    """Activation curve: 1 when touching, falling linearly to 0 at the sensor's reach (monotone, SPEC 2)."""
    return np.clip(1.0 - distances / reach, 0.0, 1.0)


def ir_readings(state: WorldState, rng: np.random.Generator) -> np.ndarray:
    """Noisy IR readings in [0, 1], shape (n, ir_count); nothing in range reads exactly 0."""
    clean = ir_activation(ir_distances(state), state.config.ir_range)
    noise = rng.normal(0.0, state.config.ir_noise, size=clean.shape)
    return np.where(clean > 0, np.clip(clean + noise, 0.0, 1.0), 0.0)


def emitters(state: WorldState, colour: str) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m, 2) of everything that shows `colour`, and the robot index of each (-1 for nest or prey)."""
    if colour == "red":
        if state.prey is None:
            return np.empty((0, 2)), np.empty(0, dtype=np.int64)
        return state.prey[None, :], np.array([-1])
    robots = np.flatnonzero(state.leds == Led[colour.upper()])
    positions = state.positions[robots]
    if colour == "blue":  # the nest shows blue and counts as a chain member (paper 4)
        return np.vstack([state.nest[None, :], positions]), np.concatenate([[-1], robots])
    return positions, robots


def coarse_distance(distance: np.ndarray, precise: float, bin_width: float) -> np.ndarray:
    """Distances beyond `precise` are reported only as the centre of their `bin_width` bin (paper 3)."""
    bins = np.floor((distance - precise) / bin_width)
    return np.where(distance <= precise, distance, precise + (bins + 0.5) * bin_width)


def camera_blobs(state: WorldState, colour: str, rng: np.random.Generator) -> np.ndarray:
    """The K nearest blobs of `colour` each robot sees, shape (n, K, 4): cos, sin of the bearing, distance, valid.

    Distances and ranges are centre to centre. Bearings are relative to the heading and carry Gaussian noise;
    distances are precise (small noise) up to `camera_precise_distance` and coarse beyond.
    """
    c = state.config
    k = c.blobs_per_colour
    n = state.n_robots
    out = np.zeros((n, k, BLOB_FIELDS))
    positions, owners = emitters(state, colour)
    if len(positions) == 0:
        return out
    delta = positions[None, :, :] - state.positions[:, None, :]  # (n, m, 2)
    distance = np.hypot(delta[..., 0], delta[..., 1])  # (n, m)
    visible = (distance <= state.range_of(colour)[:, None]) & (owners[None, :] != np.arange(n)[:, None])
    bearing = np.arctan2(delta[..., 1], delta[..., 0]) - state.headings[:, None]
    bearing = bearing + rng.normal(0.0, c.camera_bearing_noise, size=bearing.shape)
    measured = np.abs(distance + rng.normal(0.0, c.camera_distance_noise, size=distance.shape))
    measured = coarse_distance(measured, c.camera_precise_distance, c.camera_coarse_bin)
    sort_key = np.where(visible, distance, np.inf)
    order = np.argsort(sort_key, axis=1, kind="stable")[:, :k]  # nearest first, (n, <=k)
    rows = np.arange(n)[:, None]
    valid = np.isfinite(sort_key[rows, order])
    width = order.shape[1]
    out[:, :width, BLOB_COS] = np.where(valid, np.cos(bearing[rows, order]), 0.0)
    out[:, :width, BLOB_SIN] = np.where(valid, np.sin(bearing[rows, order]), 0.0)
    out[:, :width, BLOB_DISTANCE] = np.where(valid, measured[rows, order], 0.0)
    out[:, :width, BLOB_VALID] = valid
    return out


@lru_cache(maxsize=None)
def _ir_offsets(ir_count: int) -> np.ndarray:
    """Sensor angles relative to the heading, as `ir_directions` computes them (read-only, shared)."""
    offsets = 2 * np.pi * np.arange(ir_count) / ir_count
    offsets.flags.writeable = False
    return offsets


_NO_PREY = np.zeros(2)
_NO_PREY.flags.writeable = False


def observe(state: WorldState, rng: np.random.Generator) -> np.ndarray:
    """Every robot's flat observation, shape (n, layout.size), float32 (see `ObservationLayout`).

    The numba path, three kernels: IR, blob selection, assembly; the same values and noise draws as
    `observe_reference`. The noise is drawn as one flat standard-normal array (IR, then bearing and distance per
    colour with emitters): exactly the stream of the reference's separate `rng.normal(0.0, scale, shape)` calls,
    scaled as numpy scales them (0.0 + scale * z).
    """
    c = state.config
    n, k, n_ir = state.n_robots, c.blobs_per_colour, c.ir_count
    has_prey = state.prey is not None
    prey = state.prey if has_prey else _NO_PREY
    ir_clean = np.empty((n, n_ir))
    kernels.ir_activations(state.positions, state.headings, prey, has_prey, _ir_offsets(n_ir), c.robot_radius,
                           c.ir_range, c.half_size, c.nest_radius, c.prey_radius, ir_clean)
    counts = np.empty(len(CAMERA_COLOURS), dtype=np.int64)
    selected = np.empty((3, n, len(CAMERA_COLOURS), k))  # dx, dy, distance of the K nearest blobs
    emitter = np.empty((n, len(CAMERA_COLOURS), k), dtype=np.int64)
    kernels.select_blobs(state.positions, state.leds, state.ranges, prey, has_prey, counts, selected[0],
                         selected[1], emitter, selected[2])
    normals = rng.standard_normal(n * (n_ir + 2 * int(counts.sum())))
    atan = np.arctan2(selected[1], selected[0])  # numpy's, as the reference: it differs from libm's (SVML)
    obs = np.empty((n, layout_for(c).size), dtype=np.float32)
    kernels.assemble_observation(ir_clean, state.headings, state.leds, counts, atan, emitter, selected[2], normals,
                                 c.ir_noise, c.camera_bearing_noise, c.camera_distance_noise,
                                 c.camera_precise_distance, c.camera_coarse_bin, obs)
    return _within_reporting_limit(obs, c)


def observe_reference(state: WorldState, rng: np.random.Generator) -> np.ndarray:
    """`observe` in plain numpy: the definition the kernels are tested against."""
    layout = layout_for(state.config)
    obs = np.zeros((state.n_robots, layout.size), dtype=np.float32)
    obs[:, layout.ir] = ir_readings(state, rng)
    for colour in CAMERA_COLOURS:
        obs[:, layout.blobs(colour)] = camera_blobs(state, colour, rng).reshape(state.n_robots, -1)
    obs[np.arange(state.n_robots), layout.own_led.start + state.leds] = 1.0
    return _within_reporting_limit(obs, state.config)


def _within_reporting_limit(obs: np.ndarray, config: ChainEnvConfig) -> np.ndarray:
    """The camera reports no distance beyond its limit (the largest range + one coarse bin, the top of the
    observation bounds); only distance noise far above the paper's ever reaches it. Clips `obs` in place."""
    return np.minimum(obs, _observation_high(config), out=obs)


@lru_cache(maxsize=16)
def _observation_high(config: ChainEnvConfig) -> np.ndarray:
    high = observation_bounds(config)[1]
    high.flags.writeable = False  # shared by every call for this config
    return high


def observation_bounds(config: ChainEnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """Per-element low and high of the observation vector, for the env's Box space."""
    layout = layout_for(config)
    low = np.zeros(layout.size, dtype=np.float32)
    high = np.ones(layout.size, dtype=np.float32)
    far = max(config.red_range_max, config.led_range_max) + config.camera_coarse_bin
    for colour in CAMERA_COLOURS:
        blobs = np.arange(layout.blobs(colour).start, layout.blobs(colour).stop).reshape(-1, BLOB_FIELDS)
        low[blobs[:, BLOB_COS]] = -1.0
        low[blobs[:, BLOB_SIN]] = -1.0
        high[blobs[:, BLOB_DISTANCE]] = far
    return low, high
