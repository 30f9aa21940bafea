"""numba kernels for the reference controller's step: Fig. 4's transitions, then the motor schemas, wheel speeds and
the LED, for every robot in one pass over its observation row.

They compute what `ChainController`'s numpy reference (`transition`, `motion`, `schemas.to_wheels`) computes,
operation for operation (no fastmath, so no reordering and no FMAs), reading the observation the way
`Perception.from_observations` does. Random draws stay in numpy, in the reference's order, and are passed in, so
both paths see the same numbers. Two results can differ in the last bit of a float64: `np.arctan2` is SVML on
AVX-512 machines where the kernel calls libm, and the IR sum of collision avoidance is a BLAS matmul in numpy. The
actions are float32, so such a difference almost never reaches them; `tests/test_controller_kernels.py` runs both
paths side by side on whole episodes and requires identical actions and states.

The constants come in as one float64 array in `CONSTANT_NAMES` order (numba's cache would not see a change to
constants imported from other modules).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from chainenv import layout as _layout

_jit = numba.njit(cache=True, nogil=True)
_inlined = numba.njit(cache=True, nogil=True, inline="always")  # a helper shared by two kernels, inlined in both

SEARCH, EXPLORE, CHAIN, FINISHED = 0, 1, 2, 3  # `controller.Behaviour`
RED, BLUE, YELLOW = 0, 1, 3  # camera colours; blue, green, yellow are also their LED values (OFF = 0)
BLOB_FIELDS = 4  # per blob record: cos, sin, distance, valid
N_COLOURS = 4
N_LEDS = 4
if (_layout.CAMERA_COLOURS != ("red", "blue", "green", "yellow") or _layout.BLOB_FIELDS != BLOB_FIELDS
        or (_layout.BLOB_COS, _layout.BLOB_SIN, _layout.BLOB_DISTANCE, _layout.BLOB_VALID) != (0, 1, 2, 3)
        or len(_layout.Led) != N_LEDS or (_layout.ACTION_LAYOUT.wheels, _layout.ACTION_LAYOUT.led_scores)
        != (slice(0, 2), slice(2, 6))):
    raise ImportError("policies.controller_kernels is out of step with chainenv.layout; update its constants")

CONSTANT_NAMES = ("p_explore_to_chain", "p_chain_to_explore", "prey_finish_distance", "finished_hold", "reached",
                  "nest_arrival", "cos_folded", "chain_spacing", "spacing_deadband", "cos_align_below",
                  "avoid_gain", "align_gain", "stop_below", "obstacle_ir", "successor_distance", "tail_prey_pull",
                  "max_turn", "turn_saturation", "orbit_radius", "finished_reach", "prey_join_distance",
                  "nest_look_steps")
if len(CONSTANT_NAMES) != 22:
    raise ImportError("CONSTANT_NAMES and the positions below must list the same constants")
# positions in the constants array, in CONSTANT_NAMES order
(P_JOIN, P_LEAVE, PREY_FINISH, FINISHED_HOLD, REACHED, NEST_ARRIVAL, COS_FOLDED, CHAIN_SPACING,
 SPACING_DEADBAND, COS_ALIGN_BELOW, AVOID_GAIN, ALIGN_GAIN, STOP_BELOW, OBSTACLE_IR, SUCCESSOR_DISTANCE,
 TAIL_PREY_PULL, MAX_TURN, TURN_SATURATION, ORBIT_RADIUS, FINISHED_REACH, PREY_JOIN, NEST_LOOK) = range(22)


@_jit
def _next_led(led: int) -> int:
    return led % 3 + 1


@_jit
def _previous_led(led: int) -> int:
    return (led - 2) % 3 + 1


@_jit
def _nearest(obs: np.ndarray, i: int, ir_count: int, k: int, colour: int, field: int) -> float:
    """Field of robot i's nearest blob of `colour`, as float64."""
    return np.float64(obs[i, ir_count + colour * k * BLOB_FIELDS + field])


@_jit
def _sees(obs: np.ndarray, i: int, ir_count: int, k: int, colour: int) -> bool:
    return _nearest(obs, i, ir_count, k, colour, 3) > 0.5


@_jit
def _distance_to(obs: np.ndarray, i: int, ir_count: int, k: int, colour: int) -> float:
    """Measured distance to the nearest blob of `colour`; inf when none is in view (`Perception.distance_to`)."""
    if _sees(obs, i, ir_count, k, colour):
        return _nearest(obs, i, ir_count, k, colour, 2)
    return np.inf


@_jit
def transition(obs: np.ndarray, ir_count: int, k: int, behaviour: np.ndarray, follow: np.ndarray,
               homeward: np.ndarray, look: np.ndarray, join_draw: np.ndarray, leave_draw: np.ndarray,
               c: np.ndarray) -> bool:
    """Fig. 4's transitions of every robot (`ChainController.transition`), in place on behaviour, follow, homeward
    and look. Returns whether any robot now searches (the reference then draws the search walk's numbers)."""
    p_join, p_leave, prey_finish, reached_below = c[P_JOIN], c[P_LEAVE], c[PREY_FINISH], c[REACHED]
    nest_arrival, cos_folded, prey_join = c[NEST_ARRIVAL], c[COS_FOLDED], c[PREY_JOIN]
    successor_distance = c[SUCCESSOR_DISTANCE]
    any_search = False
    for i in range(obs.shape[0]):
        nearest_chain = nearest_chain_led(obs, i, ir_count, k)
        sees_chain = nearest_chain != 0
        was = behaviour[i]
        if was == SEARCH:
            if sees_chain:
                behaviour[i] = EXPLORE
                follow[i] = nearest_chain
                homeward[i] = False
                look[i] = 0
        elif was == EXPLORE:
            if not sees_chain:
                behaviour[i] = SEARCH
            else:
                _explore_transition(obs, i, ir_count, k, behaviour, follow, homeward, look, nearest_chain,
                                    join_draw[i], p_join, prey_finish, reached_below, nest_arrival, prey_join,
                                    successor_distance, int(c[NEST_LOOK]))
        else:  # CHAIN or FINISHED
            f = follow[i]
            if not _sees(obs, i, ir_count, k, f):
                behaviour[i] = SEARCH
            elif was == CHAIN:
                successor_colour = _next_led(_next_led(f))
                successor = _distance_to(obs, i, ir_count, k, successor_colour) < successor_distance
                dot = (_nearest(obs, i, ir_count, k, f, 0) * _nearest(obs, i, ir_count, k, successor_colour, 0)
                       + _nearest(obs, i, ir_count, k, f, 1) * _nearest(obs, i, ir_count, k, successor_colour, 1))
                if successor and dot > cos_folded:
                    behaviour[i] = SEARCH
                elif not successor and leave_draw[i] < p_leave:
                    behaviour[i] = EXPLORE
                    homeward[i] = True
        any_search = any_search or behaviour[i] == SEARCH
    return any_search


@_inlined
def nearest_chain_led(obs: np.ndarray, i: int, ir_count: int, k: int) -> int:
    """LED value (1..3) of robot i's nearest chain-coloured blob in view, 0 if none (`Perception.nearest_chain_led`;
    the first colour among equally near ones)."""
    nearest_chain = 0
    best = np.inf
    for colour in range(1, N_COLOURS):
        if _sees(obs, i, ir_count, k, colour):
            d = _nearest(obs, i, ir_count, k, colour, 2)
            if d < best:
                best = d
                nearest_chain = colour
    return nearest_chain


@_jit
def _explore_transition(obs: np.ndarray, i: int, ir_count: int, k: int, behaviour: np.ndarray, follow: np.ndarray,
                        homeward: np.ndarray, look: np.ndarray, nearest_chain: int, join_draw: float,
                        p_join: float, prey_finish: float, reached_below: float, nest_arrival: float,
                        prey_join: float, successor_distance: float, nest_look: int) -> None:
    """One explorer that sees a chain colour: finish, join at the prey, go on along the chain, join at the tail,
    or arrive at the nest (`ChainController._explore_transitions`)."""
    if _sees(obs, i, ir_count, k, RED):
        if _nearest(obs, i, ir_count, k, RED, 2) < prey_finish:
            behaviour[i] = FINISHED
            return
        if _sees(obs, i, ir_count, k, follow[i]) and _nearest(obs, i, ir_count, k, follow[i], 2) > prey_join:
            behaviour[i] = CHAIN
            return
    if not _sees(obs, i, ir_count, k, follow[i]):
        follow[i] = nearest_chain
    f = follow[i]
    sees_followed = _sees(obs, i, ir_count, k, f)
    reached = _distance_to(obs, i, ir_count, k, f) < reached_below
    if not homeward[i]:
        ahead = _next_led(f)
        if (reached or not sees_followed) and _linked(obs, i, ir_count, k, f, ahead, successor_distance):
            follow[i] = ahead
            look[i] = 0
        elif sees_followed and _chain_count(obs, i, ir_count, k) == 1:
            if look[i] > 0:
                look[i] -= 1
            elif join_draw < p_join:
                behaviour[i] = CHAIN
    else:
        behind = _previous_led(f)
        if (reached or not sees_followed) and _linked(obs, i, ir_count, k, f, behind, successor_distance):
            follow[i] = behind
        elif (f == BLUE and _distance_to(obs, i, ir_count, k, f) < nest_arrival
              and not _sees(obs, i, ir_count, k, YELLOW)):
            homeward[i] = False
            look[i] = nest_look


@_jit
def _chain_count(obs: np.ndarray, i: int, ir_count: int, k: int) -> int:
    """Blue, green and yellow blobs in view, over all K records (`Perception.chain_count`)."""
    count = 0
    for colour in range(1, N_COLOURS):
        for b in range(k):
            if obs[i, ir_count + (colour * k + b) * BLOB_FIELDS + 3] > 0.5:
                count += 1
    return count


@_jit
def act(obs: np.ndarray, ir_count: int, k: int, behaviour: np.ndarray, follow: np.ndarray, homeward: np.ndarray,
        circle_sign: np.ndarray, turn_steps: np.ndarray, turn_sign: np.ndarray, turn_starts: np.ndarray,
        turn_signs: np.ndarray, front_ir: np.ndarray, ir_directions: np.ndarray, c: np.ndarray,
        actions: np.ndarray) -> None:
    """The behaviours' motion (`ChainController.motion`), wheel speeds (`schemas.to_wheels`) and LEDs
    (`ChainController.leds`) into actions (n, 6), float32. Updates the search walk's turn_steps and turn_sign;
    turn_starts and turn_signs are its draws (n,) (unused when nobody searches)."""
    for i in range(obs.shape[0]):
        b = behaviour[i]
        f = follow[i]
        if b == SEARCH:
            x, y = _search_walk(obs, i, turn_steps, turn_sign, turn_starts, turn_signs, front_ir, c[OBSTACLE_IR])
        elif b == EXPLORE:
            x, y = _explore(obs, i, ir_count, k, f, homeward[i], circle_sign[i], c[ORBIT_RADIUS],
                            c[SUCCESSOR_DISTANCE])
        elif b == CHAIN:
            x, y = _hold_chain(obs, i, ir_count, k, f, c)
        else:
            x, y = _finished(obs, i, ir_count, k, f, c)
        lit = b == CHAIN or b == FINISHED
        write_action(obs, i, ir_count, x, y, _next_led(f) if lit else 0, ir_directions, c, actions)


@_inlined
def write_action(obs: np.ndarray, i: int, ir_count: int, x: float, y: float, led: int, ir_directions: np.ndarray,
                 c: np.ndarray, actions: np.ndarray) -> None:
    """Robot i's motion vector (x, y) plus collision avoidance (`schemas.collision_avoidance`), as wheel speeds
    (`schemas.to_wheels`) and the LED into actions[i] (`layout.make_actions`)."""
    avoid_x = 0.0
    avoid_y = 0.0
    for s in range(ir_count):
        reading = np.float64(obs[i, s])
        avoid_x += reading * ir_directions[s, 0]
        avoid_y += reading * ir_directions[s, 1]
    x = x + -c[AVOID_GAIN] * avoid_x
    y = y + -c[AVOID_GAIN] * avoid_y
    left, right = _to_wheels(x, y, c[STOP_BELOW], c[MAX_TURN], c[TURN_SATURATION])
    actions[i, 0] = left
    actions[i, 1] = right
    for other in range(N_LEDS):
        actions[i, 2 + other] = -1.0
    actions[i, 2 + led] = 1.0


@_jit
def _search_walk(obs: np.ndarray, i: int, turn_steps: np.ndarray, turn_sign: np.ndarray, turn_starts: np.ndarray,
                 turn_signs: np.ndarray, front_ir: np.ndarray, obstacle_ir: float) -> tuple[float, float]:
    """`schemas.search_walk` for one searcher."""
    front = -np.inf
    for s in front_ir:
        front = max(front, np.float64(obs[i, s]))
    if turn_steps[i] == 0 and front > obstacle_ir:
        turn_steps[i] = turn_starts[i]
        turn_sign[i] = turn_signs[i]
    if turn_steps[i] > 0:
        turn_steps[i] -= 1
        return 0.0, turn_sign[i]
    return 1.0, 0.0


@_jit
def _linked(obs: np.ndarray, i: int, ir_count: int, k: int, f: int, other: int, link: float) -> bool:
    """Robot i sees a blob of colour `other`, and (when it sees one of colour f) the nearest of each lie within
    `link` of each other: the neighbour in the chain of the member it follows, not a stray blob of that colour."""
    if not _sees(obs, i, ir_count, k, other):
        return False
    if not _sees(obs, i, ir_count, k, f):
        return True
    d_f = _nearest(obs, i, ir_count, k, f, 2)
    d_o = _nearest(obs, i, ir_count, k, other, 2)
    dx = d_o * _nearest(obs, i, ir_count, k, other, 0) - d_f * _nearest(obs, i, ir_count, k, f, 0)
    dy = d_o * _nearest(obs, i, ir_count, k, other, 1) - d_f * _nearest(obs, i, ir_count, k, f, 1)
    return math.sqrt(dx * dx + dy * dy) < link


@_jit
def _circle(obs: np.ndarray, i: int, ir_count: int, k: int, f: int, sign: float,
            orbit_radius: float) -> tuple[float, float]:
    """`schemas.circle_around` the nearest blob of colour f."""
    dx = _nearest(obs, i, ir_count, k, f, 0)
    dy = _nearest(obs, i, ir_count, k, f, 1)
    radial = min(max((_distance_to(obs, i, ir_count, k, f) - orbit_radius) / 0.1, -1.0), 1.0)
    return -dy * sign + radial * dx, dx * sign + radial * dy


@_jit
def _explore(obs: np.ndarray, i: int, ir_count: int, k: int, f: int, homeward: bool, sign: float,
             orbit_radius: float, link: float) -> tuple[float, float]:
    """Outward: towards a prey in view, else `_pass_along` the followed member from the neighbour before it
    (`ChainController._explore`); homeward: past it from the neighbour after it."""
    if not homeward and _sees(obs, i, ir_count, k, RED):
        return 1.0 * _nearest(obs, i, ir_count, k, RED, 0), 1.0 * _nearest(obs, i, ir_count, k, RED, 1)
    came_from = _next_led(f) if homeward else _previous_led(f)
    return _pass_along(obs, i, ir_count, k, f, came_from, sign, orbit_radius, link)


@_jit
def _pass_along(obs: np.ndarray, i: int, ir_count: int, k: int, f: int, came_from: int, sign: float,
                orbit_radius: float, link: float) -> tuple[float, float]:
    """`schemas.pass_along`: round the nearest blob of colour f to its far side from the neighbour of colour
    `came_from` (within `link` of it), else orbit it the robot's own way (`sign`)."""
    dx = _nearest(obs, i, ir_count, k, f, 0)
    dy = _nearest(obs, i, ir_count, k, f, 1)
    d_f = _distance_to(obs, i, ir_count, k, f)
    radial = min(max((d_f - orbit_radius) / 0.1, -1.0), 1.0)
    weight = 1.0
    if _linked(obs, i, ir_count, k, f, came_from, link):
        d_o = _nearest(obs, i, ir_count, k, came_from, 2)
        ux = d_f * dx - d_o * _nearest(obs, i, ir_count, k, came_from, 0)  # from that neighbour to the member
        uy = d_f * dy - d_o * _nearest(obs, i, ir_count, k, came_from, 1)
        norm = math.sqrt(ux * ux + uy * uy)
        if norm > 1e-9:
            ux /= norm
            uy /= norm
            side = -dy * ux + dx * uy  # the tangent (sign +1) along the way on from that neighbour
            if side != 0.0:
                sign = 1.0 if side > 0.0 else -1.0
            weight = min(max((1.0 + dx * ux + dy * uy) * 2.0, 0.0), 1.0)  # 0 once on the member's far side
    return (-dy * sign) * weight + radial * dx, (dx * sign) * weight + radial * dy


@_jit
def _keep_distance(obs: np.ndarray, i: int, ir_count: int, k: int, f: int, c: np.ndarray) -> tuple[float, float]:
    """`schemas.keep_distance` to the nearest blob of colour f."""
    distance = _distance_to(obs, i, ir_count, k, f)
    spacing = c[CHAIN_SPACING]
    push = -1.0 if distance < spacing - c[SPACING_DEADBAND] else (1.0 if distance > spacing else 0.0)
    return push * _nearest(obs, i, ir_count, k, f, 0), push * _nearest(obs, i, ir_count, k, f, 1)


@_jit
def _hold_chain(obs: np.ndarray, i: int, ir_count: int, k: int, f: int, c: np.ndarray) -> tuple[float, float]:
    """`schemas.hold_chain`: spacing, alignment with a successor, a tail's lean towards a prey in view."""
    x, y = _keep_distance(obs, i, ir_count, k, f, c)
    successor = _next_led(_next_led(f))
    has_next = _distance_to(obs, i, ir_count, k, successor) < c[SUCCESSOR_DISTANCE]
    align_x = 0.0
    align_y = 0.0
    if has_next:
        px, py = _nearest(obs, i, ir_count, k, f, 0), _nearest(obs, i, ir_count, k, f, 1)
        nx, ny = _nearest(obs, i, ir_count, k, successor, 0), _nearest(obs, i, ir_count, k, successor, 1)
        if px * nx + py * ny > c[COS_ALIGN_BELOW]:
            inward_x = px + nx
            inward_y = py + ny
            norm = math.sqrt(inward_x * inward_x + inward_y * inward_y)
            if norm > 1e-9:
                inward_x = inward_x / norm
                inward_y = inward_y / norm
            else:
                inward_x = 0.0
                inward_y = 0.0
            align_x = c[ALIGN_GAIN] * inward_x
            align_y = c[ALIGN_GAIN] * inward_y
    x = x + align_x
    y = y + align_y
    lean_x = 0.0
    lean_y = 0.0
    if not has_next and _sees(obs, i, ir_count, k, RED):
        lean_x = c[TAIL_PREY_PULL] * _nearest(obs, i, ir_count, k, RED, 0)
        lean_y = c[TAIL_PREY_PULL] * _nearest(obs, i, ir_count, k, RED, 1)
    return x + lean_x, y + lean_y


@_jit
def _finished(obs: np.ndarray, i: int, ir_count: int, k: int, f: int, c: np.ndarray) -> tuple[float, float]:
    """`ChainController._finished`: close in on the prey while the previous neighbour is within reach."""
    x = 0.0
    y = 0.0
    in_reach = _distance_to(obs, i, ir_count, k, f) <= c[FINISHED_REACH]
    closing = _sees(obs, i, ir_count, k, RED) and _nearest(obs, i, ir_count, k, RED, 2) > c[FINISHED_HOLD]
    if in_reach and closing:
        x = 1.0 * _nearest(obs, i, ir_count, k, RED, 0)
        y = 1.0 * _nearest(obs, i, ir_count, k, RED, 1)
    keep_x, keep_y = _keep_distance(obs, i, ir_count, k, f, c)
    return x + keep_x, y + keep_y


@_jit
def _to_wheels(x: float, y: float, stop_below: float, max_turn: float,
               turn_saturation: float) -> tuple[float, float]:
    """`schemas.to_wheels` for one vector."""
    length = min(math.sqrt(x * x + y * y), 1.0)
    if length < stop_below:
        return 0.0, 0.0
    angle = math.atan2(y, x)
    forward = length * min(max(math.cos(angle), 0.0), 1.0)
    turn = max_turn * min(max(angle / turn_saturation, -1.0), 1.0) * (1.0 if length > 0 else 0.0)
    left = forward - turn
    right = forward + turn
    scale = max(max(abs(left), abs(right)), 1.0)
    return left / scale, right / scale
