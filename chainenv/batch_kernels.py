"""numba kernels of the batched engine: one control step of env b of a batch, all in compiled code.

Physics: the force-driven differential drive of `World.step` (`kernels.drive_forces`'s formula) integrated as
Chipmunk integrates it (position with the old velocity plus the bias velocity, then velocity with the force; damping
1, no gravity), and its own frictionless, inelastic contact model in Chipmunk's form: circles against circles (robots,
the static nest and prey) and the four walls' inner faces, contacts found after the position update, a bias velocity
of `bias_coef` x (penetration - slop) / dt, accumulated normal impulses warm-started from the previous sub-step and
up to `iterations` Gauss-Seidel passes (fewer once no impulse changes by `solver_tolerance` in a pass). Without
contacts this is pymunk's motion to rounding (tests/test_batch.py); with them it is the same model, not the same bits
(docs/engine-validation.md).

Sensing and the path test reuse `chainenv.kernels` (IR, blob selection, assembly, chain search). Noise comes from a
per-env xoshiro256** stream (`next_u64`, normals in pairs by the polar method), drawn only where a reading uses it,
so an env's results depend on its own seeds alone. arctan2 is evaluated here (libm), and IR rays are rotations of
the sensor directions, so observations equal the env's (SVML arctan2, cos and sin per ray) only to rounding.

The batch arrays come as one tuple (`BatchWorld` in `chainenv.batch` builds it; `WORLD_FIELDS` names its entries) and one
float64 parameter array (`PARAM_NAMES`). A numba call that is not inlined passes every array of such a tuple as its
separate fields (some 10 ns an array), so the functions a control step calls (`physics_step`, the sub-step and its
parts, `observe`, `track_path`) are compiled into their callers (`_inline`); called from Python they are ordinary
functions. Speed changes here keep every trial's results bit for bit (tests/test_engine_results.py).
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from types import ModuleType

import numba
import numpy as np

from chainenv import kernels

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")  # no zero-division checks: every divisor is
# positive (dt, masses, wheel base) or tested first (distances)
_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")  # compiled into the caller


def source_digest(*modules: ModuleType) -> int:
    """A 56-bit digest of the modules' source files.

    numba's disk cache does not notice when a jitted function calls one from another module that has changed. A
    function built as a closure over this digest of its callees' modules is keyed on it in the cache (numba hashes
    closure values), so a change to a callee compiles the caller afresh.
    """
    digest = hashlib.sha256()
    for module in modules:
        digest.update(Path(module.__file__).read_bytes())
    return int.from_bytes(digest.digest()[:7], "little")

PARAM_NAMES = ("mass", "moment", "physics_dt", "substeps", "control_dt", "robot_radius", "nest_radius", "prey_radius",
               "half_size", "max_speed", "wheel_base", "ir_range", "ir_noise", "bearing_noise", "distance_noise",
               "precise", "coarse_bin", "slop", "bias_coef", "iterations", "solver_tolerance", "neighbour_margin",
               "path_prey_gap", "hold_time", "success_tolerance")
(MASS, MOMENT, PHYSICS_DT, SUBSTEPS, CONTROL_DT, ROBOT_RADIUS, NEST_RADIUS, PREY_RADIUS, HALF_SIZE, MAX_SPEED,
 WHEEL_BASE, IR_RANGE, IR_NOISE, BEARING_NOISE, DISTANCE_NOISE, PRECISE, COARSE_BIN, SLOP, BIAS_COEF, ITERATIONS,
 SOLVER_TOLERANCE, NEIGHBOUR_MARGIN, PATH_PREY_GAP, HOLD_TIME, SUCCESS_TOLERANCE) = range(25)
if len(PARAM_NAMES) != 25:
    raise ImportError("PARAM_NAMES and the positions below must list the same parameters")

WORLD_FIELDS = ("positions", "headings", "velocities", "spins", "bias_velocities", "ranges", "prey", "has_prey",
                "leds", "impulses", "contacts", "n_contacts", "rng", "time", "steps", "path_since",
                "first_path_time", "completion_time", "path", "path_length", "depths", "parents", "nest_distance",
                "longest_end")
N_STATIC = 6  # static contact partners per robot: walls at -x, +x, -y, +y, the nest, the prey
SMALLEST_NORMAL = float(np.finfo(np.float64).tiny)
"""A robot's spin below this (a subnormal, the residue of braking to a stop) is set to 0: its turn could not move a
heading (heading + turn == heading), and every subnormal operation costs the CPU a hundred times an ordinary one."""
CONTACTS_PER_ROBOT = 9  # robot-robot (at most 6 for equal discs without deep overlap, 8 allowed) + walls/nest/prey

# --- the per-env random stream: xoshiro256** (Blackman & Vigna), state (4,) uint64 ---


@_jit
def _rotl(x: np.uint64, k: int) -> np.uint64:
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@_jit
def next_u64(s: np.ndarray) -> np.uint64:
    """The next 64 random bits of stream s (4,) uint64, advanced in place."""
    result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)
    t = s[1] << np.uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@_jit
def uniform(s: np.ndarray) -> float:
    """Uniform in [0, 1), 53 bits."""
    return float(next_u64(s) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@_jit
def normal_pair(s: np.ndarray) -> tuple[float, float]:
    """Two independent standard normals (Marsaglia's polar method: no trigonometry)."""
    while True:
        u = 2.0 * uniform(s) - 1.0
        v = 2.0 * uniform(s) - 1.0
        r2 = u * u + v * v
        if 0.0 < r2 < 1.0:
            f = math.sqrt(-2.0 * math.log(r2) / r2)
            return u * f, v * f


# --- physics ---


@_jit
def _store(scratch: np.ndarray, count: int, a: int, partner: int, nx: float, ny: float, depth: float) -> int:
    """Record a contact (robot a, partner: robot index or n + static index; normal from a to the partner)."""
    if count >= scratch.shape[0]:
        raise RuntimeError("chainenv.batch: more contacts than the contact buffer holds")
    scratch[count, 0] = a
    scratch[count, 1] = partner
    scratch[count, 2] = nx
    scratch[count, 3] = ny
    scratch[count, 4] = depth
    return count + 1


@_inline
def _find_contacts(pos: np.ndarray, prey: np.ndarray, has_prey: bool, impulses: np.ndarray, p: np.ndarray,
                   scratch: np.ndarray, neighbours: np.ndarray, n_neighbours: np.ndarray) -> int:
    """Overlapping pairs after the position update (robot-robot among the neighbour lists, robot-wall, robot-nest,
    robot-prey), in that order per robot, each with its normal mass, bias velocity and warm-start impulse
    (Chipmunk's pre-step)."""
    n = pos.shape[0]
    r = p[ROBOT_RADIUS]
    h = p[HALF_SIZE]
    two_r = 2 * r
    count = 0
    for a in range(n):
        ax = pos[a, 0]
        ay = pos[a, 1]
        for k in range(n_neighbours[a]):
            j = neighbours[a, k]
            dx = pos[j, 0] - ax
            dy = pos[j, 1] - ay
            distsq = dx * dx + dy * dy
            if distsq < two_r * two_r:
                dist = math.sqrt(distsq)
                if dist > 0.0:
                    count = _store(scratch, count, a, j, dx / dist, dy / dist, dist - two_r)
                else:
                    count = _store(scratch, count, a, j, 1.0, 0.0, -two_r)
        # walls: inner faces at -h, +h (x), -h, +h (y); the normal points from the robot into the wall
        if ax - r < -h:
            count = _store(scratch, count, a, n + 0, -1.0, 0.0, (ax + h) - r)
        if ax + r > h:
            count = _store(scratch, count, a, n + 1, 1.0, 0.0, (h - ax) - r)
        if ay - r < -h:
            count = _store(scratch, count, a, n + 2, 0.0, -1.0, (ay + h) - r)
        if ay + r > h:
            count = _store(scratch, count, a, n + 3, 0.0, 1.0, (h - ay) - r)
        for s in range(2 if has_prey else 1):  # the nest at the origin, the prey
            cx = 0.0 if s == 0 else prey[0]
            cy = 0.0 if s == 0 else prey[1]
            radius = p[NEST_RADIUS] if s == 0 else p[PREY_RADIUS]
            dx = cx - ax
            dy = cy - ay
            distsq = dx * dx + dy * dy
            if distsq < (r + radius) * (r + radius):
                dist = math.sqrt(distsq)
                nx, ny = (dx / dist, dy / dist) if dist > 0.0 else (1.0, 0.0)
                count = _store(scratch, count, a, n + 4 + s, nx, ny, dist - (r + radius))
    robot_inv = 1.0 / p[MASS]
    for c in range(count):
        partner = int(scratch[c, 1])
        m_sum = robot_inv + (robot_inv if partner < n else 0.0)
        depth = scratch[c, 4]
        scratch[c, 4] = 1.0 / m_sum
        scratch[c, 5] = -p[BIAS_COEF] * min(0.0, depth + p[SLOP]) / p[PHYSICS_DT]
        scratch[c, 6] = impulses[int(scratch[c, 0]), partner]  # warm start: last sub-step's accumulated impulse
        scratch[c, 7] = 0.0  # accumulated bias impulse
    return count


@_jit
def _impulse(vel: np.ndarray, a: int, partner: int, n: int, nx: float, ny: float, j: float, m_inv: float) -> None:
    """Apply impulse j along n: -j n to robot a, +j n to a robot partner (static partners do not move)."""
    vel[a, 0] -= nx * j * m_inv
    vel[a, 1] -= ny * j * m_inv
    if partner < n:
        vel[partner, 0] += nx * j * m_inv
        vel[partner, 1] += ny * j * m_inv


@_jit
def _neighbours(pos: np.ndarray, p: np.ndarray, neighbours: np.ndarray, n_neighbours: np.ndarray,
                built_at: np.ndarray) -> None:
    """For each robot a, the robots j > a (ascending) within 2 r + margin: the only ones that can touch it before
    some robot has moved margin / 2 from `built_at`, the positions written here (a Verlet list)."""
    n = pos.shape[0]
    reach = 2 * p[ROBOT_RADIUS] + p[NEIGHBOUR_MARGIN]
    for a in range(n):
        built_at[a, 0] = pos[a, 0]
        built_at[a, 1] = pos[a, 1]
        count = 0
        for j in range(a + 1, n):
            dx = pos[j, 0] - pos[a, 0]
            dy = pos[j, 1] - pos[a, 1]
            if dx * dx + dy * dy < reach * reach:
                neighbours[a, count] = j
                count += 1
        n_neighbours[a] = count


@_inline
def _moved_too_far(pos: np.ndarray, built_at: np.ndarray, margin: float) -> bool:
    """Whether some robot has moved margin / 2 or more since the neighbour lists were built."""
    limit = (margin / 2) * (margin / 2)
    for a in range(pos.shape[0]):
        dx = pos[a, 0] - built_at[a, 0]
        dy = pos[a, 1] - built_at[a, 1]
        if dx * dx + dy * dy >= limit:
            return True
    return False


@_inline
def _rotate(forces: np.ndarray, i: int, turn: float) -> None:
    """Turn robot i's heading cosine and sine (forces[i, 3:5]) by `turn` radians: a rotation by the turn's Taylor
    cosine and sine, to rounding for a sub-step's turn (under 0.05 rad), libm's beyond. forces[i, 5:8] keep the
    last turn and its cosine and sine: a robot at its target spin turns by the same amount sub-step after sub-step
    (most sub-steps), and the same turn gives the same bits without the series."""
    if turn == 0.0:
        return
    if turn == forces[i, 5]:  # the same turn as robot i's last rotation: the same cosine and sine
        c = forces[i, 6]
        s = forces[i, 7]
    elif abs(turn) < 0.05:
        t2 = turn * turn
        c = 1.0 - t2 / 2 * (1.0 - t2 / 12 * (1.0 - t2 / 30 * (1.0 - t2 / 56)))
        s = turn * (1.0 - t2 / 6 * (1.0 - t2 / 20 * (1.0 - t2 / 42 * (1.0 - t2 / 72))))
    else:
        c = math.cos(turn)
        s = math.sin(turn)
    forces[i, 5] = turn
    forces[i, 6] = c
    forces[i, 7] = s
    cos_h = forces[i, 3]
    sin_h = forces[i, 4]
    forces[i, 3] = cos_h * c - sin_h * s
    forces[i, 4] = sin_h * c + cos_h * s


@_inline
def substep(pos: np.ndarray, head: np.ndarray, vel: np.ndarray, spin: np.ndarray, bias: np.ndarray,
            impulses: np.ndarray, pairs: np.ndarray, n_pairs: int, prey: np.ndarray, has_prey: bool,
            forward: np.ndarray, target_spin: np.ndarray, p: np.ndarray, phys: tuple) -> int:
    """One physics step of one env: drive forces, position update, contacts, velocity update, impulse solver.
    forces (n, 8): fx, fy, torque (written here), the heading's cosine and sine (kept up to date here) and the last
    rotation's turn, cosine and sine (`_rotate`).

    pairs[:n_pairs] are the contacts of the last sub-step (their impulses are kept in `impulses` for the warm
    start); returns the number of this sub-step's contacts, now in pairs. phys: `physics_step`'s work arrays."""
    scratch, forces, _, _, neighbours, n_neighbours, built_at = phys
    n = pos.shape[0]
    mass, moment, dt = p[MASS], p[MOMENT], p[PHYSICS_DT]
    m_inv = 1.0 / mass
    i_inv = 1.0 / moment
    for i in range(n):  # kernels.drive_forces, from the state the last sub-step left
        target_vx = forces[i, 3] * forward[i]  # forces[:, 3:5]: cos and sin of the heading
        target_vy = forces[i, 4] * forward[i]
        forces[i, 0] = mass * (target_vx - vel[i, 0]) / dt
        forces[i, 1] = mass * (target_vy - vel[i, 1]) / dt
        forces[i, 2] = moment * (target_spin[i] - spin[i]) / dt
    for i in range(n):  # cpBodyUpdatePosition
        pos[i, 0] = pos[i, 0] + (vel[i, 0] + bias[i, 0]) * dt
        pos[i, 1] = pos[i, 1] + (vel[i, 1] + bias[i, 1]) * dt
        turn = (spin[i] + 0.0) * dt
        head[i] = head[i] + turn
        _rotate(forces, i, turn)
        bias[i, 0] = 0.0
        bias[i, 1] = 0.0
    if _moved_too_far(pos, built_at, p[NEIGHBOUR_MARGIN]):
        _neighbours(pos, p, neighbours, n_neighbours, built_at)
    count = _find_contacts(pos, prey, has_prey, impulses, p, scratch, neighbours, n_neighbours)
    for i in range(n):  # cpBodyUpdateVelocity, damping 1, no gravity
        vel[i, 0] = vel[i, 0] + (0.0 + forces[i, 0] * m_inv) * dt
        vel[i, 1] = vel[i, 1] + (0.0 + forces[i, 1] * m_inv) * dt
        turning = spin[i] + forces[i, 2] * i_inv * dt
        spin[i] = turning if abs(turning) >= SMALLEST_NORMAL else 0.0  # see SMALLEST_NORMAL
    for c in range(count):  # warm start
        _impulse(vel, int(scratch[c, 0]), int(scratch[c, 1]), n, scratch[c, 2], scratch[c, 3], scratch[c, 6], m_inv)
    for it in range(int(p[ITERATIONS]) if count else 0):
        largest = 0.0  # the largest impulse change of this pass: converged below the tolerance
        for cc in range(count):
            c = cc if it % 2 == 0 else count - 1 - cc  # symmetric Gauss-Seidel: alternate the sweep direction
            a = int(scratch[c, 0])
            q = int(scratch[c, 1])
            nx = scratch[c, 2]
            ny = scratch[c, 3]
            n_mass = scratch[c, 4]
            qbx = bias[q, 0] if q < n else 0.0
            qby = bias[q, 1] if q < n else 0.0
            qvx = vel[q, 0] if q < n else 0.0
            qvy = vel[q, 1] if q < n else 0.0
            vbn = (qbx - bias[a, 0]) * nx + (qby - bias[a, 1]) * ny
            vrn = (qvx - vel[a, 0]) * nx + (qvy - vel[a, 1]) * ny
            jb_old = scratch[c, 7]
            scratch[c, 7] = max(jb_old + (scratch[c, 5] - vbn) * n_mass, 0.0)
            jn_old = scratch[c, 6]
            scratch[c, 6] = max(jn_old - vrn * n_mass, 0.0)
            _impulse(bias, a, q, n, nx, ny, scratch[c, 7] - jb_old, m_inv)
            _impulse(vel, a, q, n, nx, ny, scratch[c, 6] - jn_old, m_inv)
            largest = max(largest, abs(scratch[c, 7] - jb_old), abs(scratch[c, 6] - jn_old))
        if largest < p[SOLVER_TOLERANCE]:
            break
    for c in range(n_pairs):  # forget last sub-step's impulses, keep this one's
        impulses[pairs[c, 0], pairs[c, 1]] = 0.0
    for c in range(count):
        a = int(scratch[c, 0])
        q = int(scratch[c, 1])
        impulses[a, q] = scratch[c, 6]
        pairs[c, 0] = a
        pairs[c, 1] = q
    return count


@_inline
def physics_step(w: tuple, b: int, wheels: np.ndarray, p: np.ndarray, phys: tuple) -> None:
    """One control step of env b's physics: wheels (n, 2) in [-1, 1] as `World.step`, then the clock.

    phys: work arrays shared by the batch's envs (`BatchWorld.physics`): contacts (9 n, 8), forces (n, 8), forward
    and target spin (n,), the neighbour lists (n, n) and their lengths (n,), where they were built (n, 2)."""
    _, forces, forward, target_spin, neighbours, n_neighbours, built_at = phys
    pos, head, vel, spin, bias, impulses, pairs = w[0][b], w[1][b], w[2][b], w[3][b], w[4][b], w[9][b], w[10][b]
    prey, has_prey = w[6][b], w[7][b]
    n = wheels.shape[0]
    for i in range(n):
        left = wheels[i, 0] * p[MAX_SPEED]
        right = wheels[i, 1] * p[MAX_SPEED]
        forward[i] = (left + right) / 2
        target_spin[i] = (right - left) / p[WHEEL_BASE]
    for i in range(n):  # exact at the start of every control step; rotated through its sub-steps
        forces[i, 3] = np.cos(head[i])
        forces[i, 4] = np.sin(head[i])
    _neighbours(pos, p, neighbours, n_neighbours, built_at)
    n_pairs = w[11][b]
    for _ in range(int(p[SUBSTEPS])):
        n_pairs = substep(pos, head, vel, spin, bias, impulses, pairs, n_pairs, prey, has_prey, forward,
                          target_spin, p, phys)
    w[11][b] = n_pairs
    w[13][b] += p[CONTROL_DT]
    w[14][b] += 1


# --- sensing, the path test and success (ChainEnv._track_path): callers of chainenv.kernels ---


def _build_sensing(digest: int) -> tuple:  # the dispatchers observe, track_path, split_actions
    @_inline
    def observe(w: tuple, b: int, p: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray, obs: np.ndarray,
                sense: tuple, bearings: int = -1) -> None:
        """Env b's observation (n, size) float32, as `sensors.observe` (IR, K nearest blobs, own LED), noise
        from b's stream where a reading uses it. bearings >= 0: only the first `bearings` blob records per colour
        get their bearing (`kernels.assemble_observation`); the noise drawn is the same."""
        _ = digest  # keys the cache on the callees' sources
        ir_clean, counts, sel_dx, sel_dy, sel_emitter, sel_distance, atan, normals, needed, offset_directions = sense
        pos, head, ranges, prey, has_prey, leds = w[0][b], w[1][b], w[5][b], w[6][b], w[7][b], w[8][b]
        rng = w[12][b]
        n, n_ir = ir_clean.shape
        kernels.ir_activations(pos, head, prey, has_prey, ir_offsets, p[ROBOT_RADIUS], p[IR_RANGE], p[HALF_SIZE],
                               p[NEST_RADIUS], p[PREY_RADIUS], ir_clean, offset_directions)
        kernels.select_blobs(pos, leds, ranges, prey, has_prey, counts, sel_dx, sel_dy, sel_emitter, sel_distance)
        bearing_at, distance_at, _ = kernels.noise_offsets(n, n_ir, counts)
        count = 0  # the places in the reference's noise layout that a reading uses, in reading order
        for i in range(n):
            for s in range(n_ir):
                if ir_clean[i, s] > 0:
                    needed[count] = i * n_ir + s
                    count += 1
            for c in range(sel_emitter.shape[1]):
                m = counts[c]
                for q in range(sel_emitter.shape[2]):
                    j = sel_emitter[i, c, q]
                    if j >= 0:
                        if bearings < 0 or q < bearings:
                            atan[i, c, q] = math.atan2(sel_dy[i, c, q], sel_dx[i, c, q])
                        needed[count] = bearing_at[c] + i * m + j
                        needed[count + 1] = distance_at[c] + i * m + j
                        count += 2
        for k in range(0, count, 2):
            z1, z2 = normal_pair(rng)
            normals[needed[k]] = z1
            if k + 1 < count:
                normals[needed[k + 1]] = z2
        kernels.assemble_observation(ir_clean, head, leds, counts, atan, sel_emitter, sel_distance, normals,
                                     p[IR_NOISE], p[BEARING_NOISE], p[DISTANCE_NOISE], p[PRECISE], p[COARSE_BIN],
                                     obs, bearings)
        for i in range(n):  # sensors._within_reporting_limit, on the distances (`observation_bounds`: every
            for c in range(sel_emitter.shape[1]):  # other element's high is 1, which it never exceeds)
                for q in range(sel_emitter.shape[2]):
                    f = n_ir + (c * sel_emitter.shape[2] + q) * kernels.BLOB_FIELDS + 2
                    if obs[i, f] > high[f]:
                        obs[i, f] = high[f]

    @_inline
    def track_path(w: tuple, b: int, p: np.ndarray) -> bool:
        """The chain search on env b and its success bookkeeping; True once a path has held for the hold time.

        Writes depths, parents, nest_distance and longest_end (for the chain measures) and, while a path exists,
        the path's robots from the nest outward.
        """
        _ = digest
        depths, parents, nest_distance = w[20][b], w[21][b], w[22][b]
        path_end, longest_end = kernels.chain_search(w[0][b], w[8][b], w[5][b], w[6][b], w[7][b],
                                                     p[ROBOT_RADIUS], p[PREY_RADIUS], p[PATH_PREY_GAP], depths,
                                                     parents, nest_distance)
        w[23][b] = longest_end
        now = w[13][b]
        path_since, first_path, completion = w[15], w[16], w[17]
        if path_end < 0:
            path_since[b] = np.nan
            w[19][b] = 0
            return False
        length = depths[path_end]
        robot = path_end
        for k in range(length - 1, -1, -1):
            w[18][b, k] = robot
            robot = parents[robot]
        w[19][b] = length
        if np.isnan(path_since[b]):
            path_since[b] = now
        if np.isnan(first_path[b]):
            first_path[b] = now
        held = now - path_since[b] >= p[HOLD_TIME] - p[SUCCESS_TOLERANCE]
        if held and np.isnan(completion[b]):
            completion[b] = path_since[b]
        return held

    @_jit
    def split_actions(actions: np.ndarray, wheels: np.ndarray, leds: np.ndarray) -> bool:
        """`kernels.split_actions` for float32 or float64 actions (n, 6); False (and nothing written) if one is
        not finite."""
        _ = digest
        for i in range(actions.shape[0]):
            for f in range(actions.shape[1]):
                if not np.isfinite(actions[i, f]):
                    return False
        kernels.split_actions(actions, wheels, leds)  # float32 compares and clips as its float64 copy would
        return True

    return observe, track_path, split_actions


observe, track_path, split_actions = _build_sensing(source_digest(kernels))


@_jit
def chain_measures(w: tuple, b: int) -> tuple[int, float, int]:
    """Env b's longest chain (robots, reach in metres) and chain count, as `evaluation.measures.chain_measures`."""
    depths, parents, nest_distance = w[20][b], w[21][b], w[22][b]
    n_chains = 0
    for i in range(depths.shape[0]):
        if depths[i] == 1:
            n_chains += 1
    end = w[23][b]
    if end < 0:
        return 0, 0.0, n_chains
    robots = 0
    reach = 0.0
    while end >= 0:
        robots += 1
        reach = max(reach, nest_distance[end])
        end = parents[end]
    return robots, reach, n_chains


@_jit
def physics_all(w: tuple, active: np.ndarray, wheels: np.ndarray, p: np.ndarray, phys: tuple) -> None:
    """One control step of physics for every active env: wheels (B, n, 2)."""
    for b in range(active.shape[0]):
        if active[b]:
            physics_step(w, b, wheels[b], p, phys)
