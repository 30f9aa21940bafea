"""numba kernels for the env's hot path: drive forces, IR + camera + observation assembly, the chain search.

Each kernel computes exactly what its plain numpy reference computes (`sensors.observe_reference`,
`path.analyse_chains_reference`, the force lines of `World.step`), operation for operation, so that results are
bit-identical: no fastmath (LLVM then neither reorders nor fuses floating-point operations into FMAs), the same
order of additions and multiplications as the numpy expressions, the same tie-breaking (stable sort, first
argmax/argmin). The one elementary function whose numpy and libm results differ is arctan2 (numpy uses SVML on
AVX-512 machines), so it is never evaluated here: `select_blobs` hands the selected blobs' offsets back to numpy
for `np.arctan2`, and `assemble_observation` finishes. cos, sin, hypot, sqrt and floor are libm or IEEE in both.
`tests/test_kernels.py` checks every kernel against its reference on random worlds.

Compiled on first use and cached on disk (`cache=True`), so a new process pays only the cache load. numba's cache
does not see constants imported from other modules, so the layout constants are restated here and checked against
`chainenv.layout` at import.
"""

from __future__ import annotations

import numba
import numpy as np

from chainenv import layout as _layout

_jit = numba.njit(cache=True, nogil=True)

N_COLOURS = 4  # camera colours, in CAMERA_COLOURS order: red, blue, green, yellow
RED, BLUE = 0, 1
BLOB_FIELDS = 4  # per blob record: cos, sin, distance, valid
N_LEDS = 4  # own-LED one-hot, last in the observation
if (_layout.CAMERA_COLOURS[:2] != ("red", "blue") or len(_layout.CAMERA_COLOURS) != N_COLOURS
        or _layout.BLOB_FIELDS != BLOB_FIELDS or (_layout.BLOB_COS, _layout.BLOB_SIN, _layout.BLOB_DISTANCE,
                                                  _layout.BLOB_VALID) != (0, 1, 2, 3)
        or len(_layout.Led) != N_LEDS):
    raise ImportError("chainenv.kernels is out of step with chainenv.layout; update the kernels' constants")


# --- physics ---

@_jit
def drive_forces(records: np.ndarray, forward: np.ndarray, target_spin: np.ndarray, mass: float, moment: float,
                 dt: float, forces: np.ndarray) -> None:
    """Force and torque that bring each robot to its target velocity in one sub-step (see `World.step`).

    records: (>= n, 6) angle, x, y, vx, vy, spin as read from pymunk; forward, target_spin: (n,); forces: (n, 3)
    fx, fy, torque, written: force = mass * ((cos, sin)(angle) * forward - velocity) / dt, torque = moment *
    (target_spin - spin) / dt.
    """
    for i in range(forces.shape[0]):
        angle = records[i, 0]
        target_vx = np.cos(angle) * forward[i]
        target_vy = np.sin(angle) * forward[i]
        forces[i, 0] = mass * (target_vx - records[i, 3]) / dt
        forces[i, 1] = mass * (target_vy - records[i, 4]) / dt
        forces[i, 2] = moment * (target_spin[i] - records[i, 5]) / dt


@_jit
def all_finite(a: np.ndarray) -> bool:
    """True if every element of the 2-D array a is finite."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not np.isfinite(a[i, j]):
                return False
    return True


@_jit
def all_within(a: np.ndarray, low: int, high: int) -> bool:
    """True if low <= a[i] < high for every element of the 1-D array a."""
    for i in range(a.shape[0]):
        if not low <= a[i] < high:
            return False
    return True


@_jit
def split_actions(matrix: np.ndarray, wheels: np.ndarray, leds: np.ndarray) -> None:
    """wheels = clip(matrix[:, 0:2], -1, 1); leds = argmax(matrix[:, 2:6], axis=1) (first maximum), as `env.step`.

    matrix must be finite (the env checks it first)."""
    for i in range(matrix.shape[0]):
        for w in range(2):
            v = matrix[i, w]
            if v < -1.0:
                v = -1.0
            if v > 1.0:
                v = 1.0
            wheels[i, w] = v
        best = 0
        for led in range(1, 4):
            if matrix[i, 2 + led] > matrix[i, 2 + best]:
                best = led
        leds[i] = best


# --- sensing ---

@_jit
def _emitters(positions: np.ndarray, leds: np.ndarray, prey: np.ndarray, has_prey: bool,
              counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per colour, the emitters' positions (4, n + 1, 2) and owners (4, n + 1) (-1 = nest or prey); writes counts
    (4,). In `sensors.emitters` order: the prey; the nest then blue robots; green robots; yellow robots."""
    n = positions.shape[0]
    where = np.empty((N_COLOURS, n + 1, 2))
    owner = np.empty((N_COLOURS, n + 1), dtype=np.int64)
    for c in range(N_COLOURS):
        counts[c] = 0
    if has_prey:
        where[RED, 0, 0] = prey[0]
        where[RED, 0, 1] = prey[1]
        owner[RED, 0] = -1
        counts[RED] = 1
    where[BLUE, 0, 0] = 0.0
    where[BLUE, 0, 1] = 0.0
    owner[BLUE, 0] = -1
    counts[BLUE] = 1
    for i in range(n):
        c = leds[i]
        if c >= 1:
            m = counts[c]
            where[c, m, 0] = positions[i, 0]
            where[c, m, 1] = positions[i, 1]
            owner[c, m] = i
            counts[c] = m + 1
    return where, owner


@_jit
def noise_offsets(n: int, ir_count: int, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Where each colour's bearing and distance noise start in the flat standard-normal draw, and its length.

    The draw order is that of `sensors.observe_reference`: IR (n, ir_count), then for each colour with emitters,
    bearing (n, m) then distance (n, m).
    """
    bearing = np.zeros(N_COLOURS, dtype=np.int64)
    distance = np.zeros(N_COLOURS, dtype=np.int64)
    offset = n * ir_count
    for c in range(N_COLOURS):
        m = counts[c]
        if m > 0:
            bearing[c] = offset
            offset += n * m
            distance[c] = offset
            offset += n * m
    return bearing, distance, offset


@_jit
def ir_activations(positions: np.ndarray, headings: np.ndarray, prey: np.ndarray, has_prey: bool,
                   ir_offsets: np.ndarray, robot_radius: float, ir_range: float, half_size: float,
                   nest_radius: float, prey_radius: float, clean: np.ndarray,
                   offset_directions: np.ndarray | None = None) -> None:
    """Noise-free IR activations (n, ir_count), as `sensors.ir_activation(sensors.ir_distances(...))`.

    A robot with no round body within culling distance and every wall farther than its rim + reach reads 0 on all
    sensors without casting its rays: every ray then ends at the reach (t = ir_range, activation exactly 0). Rays
    of a robot whose centre is that far from every wall skip the walls (each hit would lie beyond the reach), and
    a ray that ends at the reach reads 0 without the division: the same bits as the reference, cheaper.
    offset_directions (ir_count, 2), the cosines and sines of ir_offsets, makes the rays' directions rotations of
    them by the heading: about half the work, equal to the reference only to rounding (the batch engine's choice;
    the env passes None, the reference's cos and sin of heading + offset).
    """
    n = positions.shape[0]
    n_ir = ir_offsets.shape[0]
    r = robot_radius
    reach = ir_range
    h = half_size
    n_bodies = n + 1 + (1 if has_prey else 0)  # the robots, the nest, the prey
    cx = np.empty(n_bodies)
    cy = np.empty(n_bodies)
    rad = np.empty(n_bodies)
    for j in range(n):
        cx[j] = positions[j, 0]
        cy[j] = positions[j, 1]
        rad[j] = r
    cx[n] = 0.0
    cy[n] = 0.0
    rad[n] = nest_radius
    if has_prey:
        cx[n + 1] = prey[0]
        cy[n + 1] = prey[1]
        rad[n + 1] = prey_radius
    clear_of_walls = h - r - reach - 1e-9  # a centre this far inside sees no wall (margin >> rounding)
    near = np.empty(n_bodies, dtype=np.int64)
    for i in range(n):
        px = positions[i, 0]
        py = positions[i, 1]
        n_near = 0  # culling exactly as the reference: centre gap < r + reach + radius
        for j in range(n_bodies):
            if j == i:
                continue
            gx = px - cx[j]
            gy = py - cy[j]
            gap_sq = gx * gx + gy * gy
            cull = r + reach + rad[j]
            if gap_sq > cull * cull * (1.0 + 1e-9):  # beyond by a margin far above rounding: no sqrt needed
                continue
            if np.sqrt(gap_sq) < cull:
                near[n_near] = j
                n_near += 1
        if n_near == 0 and abs(px) < clear_of_walls and abs(py) < clear_of_walls:
            for s in range(n_ir):
                clean[i, s] = 0.0
            continue
        near_walls = not (abs(px) < clear_of_walls and abs(py) < clear_of_walls)  # else every wall hit > reach
        cos_heading = np.cos(headings[i])
        sin_heading = np.sin(headings[i])
        for s in range(n_ir):
            if offset_directions is None:
                angle = headings[i] + ir_offsets[s]
                ux = np.cos(angle)
                uy = np.sin(angle)
            else:
                co = offset_directions[s, 0]
                so = offset_directions[s, 1]
                ux = cos_heading * co - sin_heading * so
                uy = sin_heading * co + cos_heading * so
            ox = px + r * ux
            oy = py + r * uy
            t = reach
            for axis in range(2 if near_walls else 0):  # walls: inner faces at +-half_size
                o = ox if axis == 0 else oy
                u = ux if axis == 0 else uy
                if u > 0:
                    hit = (h - o) / u
                elif u < 0:
                    hit = (-h - o) / u
                else:
                    hit = np.inf
                if hit < 0.0:
                    hit = 0.0
                if hit < t:
                    t = hit
            for q in range(n_near):
                j = near[q]
                wx = ox - cx[j]
                wy = oy - cy[j]
                b = ux * wx + uy * wy
                cc = wx * wx + wy * wy - rad[j] * rad[j]  # numpy's radii ** 2 is a square
                disc = b * b - cc
                if cc <= 0:
                    hit = 0.0
                elif disc >= 0:
                    entry = -b - np.sqrt(disc)
                    hit = entry if entry >= 0 else np.inf
                else:
                    hit = np.inf
                if hit < t:
                    t = hit
            if t >= reach:  # nothing within reach (t starts at the reach): 1 - reach / reach = 0 exactly
                clean[i, s] = 0.0
                continue
            a = 1.0 - t / reach
            if a < 0.0:
                a = 0.0
            if a > 1.0:
                a = 1.0
            clean[i, s] = a


@_jit
def select_blobs(positions: np.ndarray, leds: np.ndarray, ranges: np.ndarray, prey: np.ndarray, has_prey: bool,
                 counts: np.ndarray, sel_dx: np.ndarray, sel_dy: np.ndarray, sel_emitter: np.ndarray,
                 sel_distance: np.ndarray) -> None:
    """The K nearest visible blobs per robot and colour, as the stable argsort of `sensors.camera_blobs`.

    Writes counts (4,) emitters per colour; sel_* (n, 4, K): offset to the blob (for numpy's arctan2), emitter
    index (-1 = no blob), true centre distance. The exact hypot is only taken where the squared distance does not
    already put the blob beyond the range by a margin far above rounding.
    """
    n = positions.shape[0]
    k = sel_emitter.shape[2]
    where, owner = _emitters(positions, leds, prey, has_prey, counts)
    best_d = np.empty(k)
    best_j = np.empty(k, dtype=np.int64)
    for i in range(n):
        px = positions[i, 0]
        py = positions[i, 1]
        for c in range(N_COLOURS):
            reach_c = ranges[i, c]
            beyond = reach_c * reach_c * (1.0 + 1e-9)
            found = 0
            for j in range(counts[c]):
                if owner[c, j] == i:
                    continue
                dx = where[c, j, 0] - px
                dy = where[c, j, 1] - py
                if dx * dx + dy * dy > beyond:
                    continue
                d = np.hypot(dx, dy)
                if not d <= reach_c:
                    continue
                if found == k and not d < best_d[k - 1]:
                    continue
                slot = found if found < k else k - 1
                while slot > 0 and best_d[slot - 1] > d:  # strictly greater: ties keep emitter order (stable)
                    best_d[slot] = best_d[slot - 1]
                    best_j[slot] = best_j[slot - 1]
                    slot -= 1
                best_d[slot] = d
                best_j[slot] = j
                if found < k:
                    found += 1
            for q in range(k):
                if q < found:
                    j = best_j[q]
                    sel_dx[i, c, q] = where[c, j, 0] - px
                    sel_dy[i, c, q] = where[c, j, 1] - py
                    sel_emitter[i, c, q] = j
                    sel_distance[i, c, q] = best_d[q]
                else:
                    sel_dx[i, c, q] = 0.0
                    sel_dy[i, c, q] = 0.0
                    sel_emitter[i, c, q] = -1
                    sel_distance[i, c, q] = 0.0


@_jit
def assemble_observation(ir_clean: np.ndarray, headings: np.ndarray, leds: np.ndarray, counts: np.ndarray,
                         atan: np.ndarray, sel_emitter: np.ndarray, sel_distance: np.ndarray, normals: np.ndarray,
                         ir_noise: float, bearing_noise: float, distance_noise: float, precise: float,
                         bin_width: float, obs: np.ndarray, bearings: int = -1) -> None:
    """Noisy IR readings, blob records and own-LED one-hot, written into obs (n, size) float32 (all of it).

    atan: (n, 4, K) numpy's arctan2 of the selected offsets; normals: the flat standard-normal draw, scaled here as
    numpy's `normal(0.0, scale)` does (0.0 + scale * z). bearings >= 0 writes the bearing's cosine and sine of only
    the first `bearings` records per colour and leaves the others' 0 (for a reader that needs no more; the batch
    engine's reference controller); -1, the env's, writes all.
    """
    n, n_ir = ir_clean.shape
    k = sel_emitter.shape[2]
    size = obs.shape[1]
    bearing_at, distance_at, _ = noise_offsets(n, n_ir, counts)
    for i in range(n):
        for f in range(size):
            obs[i, f] = 0.0
        obs[i, size - N_LEDS + leds[i]] = 1.0
        for s in range(n_ir):
            clean = ir_clean[i, s]
            if clean > 0:
                v = clean + (0.0 + ir_noise * normals[i * n_ir + s])
                if v < 0.0:
                    v = 0.0
                if v > 1.0:
                    v = 1.0
                obs[i, s] = v
        for c in range(N_COLOURS):
            m = counts[c]
            base = n_ir + (c * k) * BLOB_FIELDS
            for q in range(k):
                j = sel_emitter[i, c, q]
                if j < 0:
                    continue
                bearing = atan[i, c, q] - headings[i]
                bearing = bearing + (0.0 + bearing_noise * normals[bearing_at[c] + i * m + j])
                noisy = sel_distance[i, c, q] + (0.0 + distance_noise * normals[distance_at[c] + i * m + j])
                measured = np.abs(noisy)
                if not measured <= precise:  # coarse beyond: the centre of its bin
                    bins = np.floor((measured - precise) / bin_width)
                    measured = precise + (bins + 0.5) * bin_width
                at = base + q * BLOB_FIELDS
                if bearings < 0 or q < bearings:
                    obs[i, at] = np.cos(bearing)
                    obs[i, at + 1] = np.sin(bearing)
                obs[i, at + 2] = measured
                obs[i, at + 3] = 1.0


# --- the chain search (path.analyse_chains) ---

@_jit
def chain_search(positions: np.ndarray, leds: np.ndarray, ranges: np.ndarray, prey: np.ndarray, has_prey: bool,
                 robot_radius: float, prey_radius: float, path_prey_gap: float,
                 depths: np.ndarray, parents: np.ndarray, nest_distance: np.ndarray) -> tuple[int, int]:
    """Breadth-first chain search from the nest, as `path.analyse_chains_reference`.

    Writes depths, parents and nest_distance (n,); returns (end of the shortest path or -1, end of the longest
    chain or -1).
    """
    n = positions.shape[0]
    green, off = 2, 0
    frontier = np.zeros(n, dtype=np.bool_)
    reached = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        depths[i] = 0
        parents[i] = -1
        nest_distance[i] = np.hypot(positions[i, 0] - 0.0, positions[i, 1] - 0.0)
        frontier[i] = leds[i] == green and nest_distance[i] <= ranges[i, 1]
    depth = 1
    any_frontier = False
    for i in range(n):
        any_frontier = any_frontier or frontier[i]
    while any_frontier:
        for i in range(n):
            if frontier[i]:
                depths[i] = depth
        for j in range(n):
            reached[j] = False
        for j in range(n):
            if depths[j] != 0 or leds[j] == off:
                continue
            for i in range(n):  # the first frontier robot linked to j is its parent (argmax in the reference)
                if not frontier[i]:
                    continue
                li = leds[i]
                if leds[j] != li % 3 + 1:
                    continue
                dx = positions[i, 0] - positions[j, 0]
                dy = positions[i, 1] - positions[j, 1]
                reach = min(ranges[i, leds[j]], ranges[j, li])
                if dx * dx + dy * dy > reach * reach * (1.0 + 1e-9):  # beyond by a margin far above rounding
                    continue
                # one hypot for both directions: j - i is exactly -(i - j), and hypot ignores the signs
                d = np.hypot(dx, dy)
                if not d <= ranges[i, leds[j]]:
                    continue
                if not d <= ranges[j, li]:
                    continue
                reached[j] = True
                parents[j] = i
                break
        any_frontier = False
        for j in range(n):
            frontier[j] = reached[j]
            any_frontier = any_frontier or reached[j]
        depth += 1
    path_end = -1
    longest_end = -1
    deepest = 0
    for i in range(n):
        if depths[i] > deepest:
            deepest = depths[i]
    if deepest == 0:
        return path_end, longest_end
    if has_prey:
        best = 0
        for i in range(n):
            if depths[i] == 0:
                continue
            gap = np.hypot(positions[i, 0] - prey[0], positions[i, 1] - prey[1]) - robot_radius - prey_radius
            if gap <= path_prey_gap and (path_end < 0 or depths[i] < best):
                path_end = i
                best = depths[i]
    for i in range(n):
        if depths[i] == deepest and (longest_end < 0 or nest_distance[i] > nest_distance[longest_end]):
            longest_end = i
    return path_end, longest_end
