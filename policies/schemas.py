"""Motor schemas (paper 4, after Arkin): each returns a desired-motion vector per robot in its own frame
(x ahead, y to the left, length 1 = full speed); the active ones are summed and turned into wheel speeds.

All functions are vectorised over robots: arrays (n, ...) in, (n, 2) out. The same schemas drive the reference
controller and the behaviour-level action wrapper for learning, so neither has its own copy.
"""

from __future__ import annotations

import numpy as np

from chainenv.layout import next_led
from policies.params import DEFAULT_PARAMS, ControllerParams
from policies.perception import RED, Perception

ALIGN_BELOW = np.radians(120.0)  # a member aligns when the angle to its two neighbours is under this (Fig. 3b)
AVOID_GAIN = 2.0
STOP_BELOW = 0.05  # vectors shorter than this leave the robot standing
OBSTACLE_IR = 0.2  # a front reading above this makes a searcher turn on the spot
SEARCH_TURN_STEPS = (3, 15)  # range of the number of control steps a searcher turns
SUCCESSOR_DISTANCE = 0.40  # a next-colour member nearer than this (measured) is one's successor in the chain
_SIGNS = np.array([-1.0, 1.0])
_AHEAD = np.array([1.0, 0.0])
MAX_TURN = 1.0  # wheel-speed difference (fraction of max speed) at a heading error of TURN_SATURATION
TURN_SATURATION = 1.0  # radians


def collision_avoidance(perception: Perception, ir_directions: np.ndarray) -> np.ndarray:
    """Away from every IR activation, weighted by its strength (always active, paper 4).

    Summed sensor by sensor, in the kernels' order (a BLAS matmul may add in another order, and where the other
    schemas cancel exactly, as a tail's prey pull and spacing push can, that last bit decides the turn)."""
    total = np.zeros((perception.n, 2))
    for s in range(ir_directions.shape[0]):
        total = total + perception.ir[:, s, None] * ir_directions[s]
    return -AVOID_GAIN * total


def go_straight(n: int) -> np.ndarray:
    """Straight ahead at full speed (the search random walk between turns); a read-only (n, 2) view."""
    return np.broadcast_to(_AHEAD, (n, 2))


def turn_on_spot(sign: np.ndarray) -> np.ndarray:
    """Pure rotation to the left (sign +1) or right (-1): a sideways vector with no forward part."""
    vectors = np.zeros((len(sign), 2))
    vectors[:, 1] = sign
    return vectors


def approach(direction: np.ndarray, gain: float = 1.0) -> np.ndarray:
    """Towards a seen object."""
    return gain * direction


def circle_around(direction: np.ndarray, distance: np.ndarray, sign: np.ndarray, radius: float) -> np.ndarray:
    """Orbit an object at `radius`: tangential motion plus a radial correction (how explorers pass along a chain)."""
    tangent = np.stack([-direction[:, 1], direction[:, 0]], axis=1) * sign[:, None]
    radial = np.clip((distance - radius) / 0.1, -1.0, 1.0)[:, None] * direction
    return tangent + radial


def pass_along(p: Perception, follow: np.ndarray, came_from: np.ndarray, sign: np.ndarray,
               radius: float) -> np.ndarray:
    """Round the followed member at `radius` to its far side from the neighbour of colour `came_from`, where the
    chain goes on, and hold there; without that neighbour in view, orbit it the robot's own way (`sign`).

    Orbiting at chain spacing with a fixed sign runs the explorer into the member's neighbours and the nest, which
    lie on that circle; passing on the far side keeps it clear of them (issue 11)."""
    direction = p.toward(follow)
    dx, dy = direction[:, 0], direction[:, 1]
    d_f = p.distance_to(follow)
    radial = np.clip((d_f - radius) / 0.1, -1.0, 1.0)
    d_o = p.distance[p.rows, came_from]
    toward_other = p.toward(came_from)
    measured = p.distance[p.rows, follow]  # d_f where the member is in view (always, for an explorer)
    ux = measured * dx - d_o * toward_other[:, 0]  # from that neighbour to the member
    uy = measured * dy - d_o * toward_other[:, 1]
    norm = np.sqrt(ux * ux + uy * uy)
    known = p.linked(follow, came_from, SUCCESSOR_DISTANCE) & (norm > 1e-9)
    safe = np.where(known, norm, 1.0)
    ux, uy = ux / safe, uy / safe
    side = -dy * ux + dx * uy  # the tangent (sign +1) along the way on from that neighbour
    sign = np.where(known & (side != 0.0), np.where(side > 0.0, 1.0, -1.0), sign)
    weight = np.where(known, np.clip((1.0 + dx * ux + dy * uy) * 2.0, 0.0, 1.0), 1.0)  # 0 on the far side
    return np.stack([(-dy * sign) * weight + radial * dx, (dx * sign) * weight + radial * dy], axis=1)


def keep_distance(direction: np.ndarray, distance: np.ndarray,
                  params: ControllerParams = DEFAULT_PARAMS) -> np.ndarray:
    """Hold about `chain_spacing` from the previous neighbour: back off when closer, close in when farther."""
    too_close = distance < params.chain_spacing - params.spacing_deadband
    too_far = distance > params.chain_spacing
    push = np.where(too_close, -1.0, np.where(too_far, 1.0, 0.0))
    return push[:, None] * direction


def align(to_previous: np.ndarray, to_next: np.ndarray, gain: float) -> np.ndarray:
    """Straighten a chain (Fig. 3b): when the two neighbours lie under 120 degrees apart, move towards the line
    between them (along the bisector), which opens the angle."""
    cos_angle = np.sum(to_previous * to_next, axis=1)
    bent = cos_angle > np.cos(ALIGN_BELOW)
    inward = to_previous + to_next
    norm = np.linalg.norm(inward, axis=1, keepdims=True)
    inward = np.divide(inward, norm, out=np.zeros_like(inward), where=norm > 1e-9)
    return np.where(bent[:, None], gain * inward, 0.0)


def to_wheels(vectors: np.ndarray) -> np.ndarray:
    """Turn desired-motion vectors (n, 2) into wheel speeds (n, 2) in [-1, 1]: steer towards the vector, drive
    forward in proportion to how well the robot already faces it, never backwards."""
    length = np.minimum(np.linalg.norm(vectors, axis=1), 1.0)
    angle = np.arctan2(vectors[:, 1], vectors[:, 0])
    forward = length * np.minimum(np.maximum(np.cos(angle), 0.0), 1.0)  # min/max: np.clip is slow on small arrays
    turn = MAX_TURN * np.minimum(np.maximum(angle / TURN_SATURATION, -1.0), 1.0) * (length > 0)
    wheels = np.stack([forward - turn, forward + turn], axis=1)
    scale = np.maximum(np.abs(wheels).max(axis=1, keepdims=True), 1.0)
    wheels = wheels / scale
    return np.where((length < STOP_BELOW)[:, None], 0.0, wheels)


def search_turn_draws(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The search walk's draws for one step: (n,) turn lengths in control steps and (n,) turn signs."""
    starts = rng.integers(*SEARCH_TURN_STEPS, size=n)
    return starts, _SIGNS[rng.integers(0, 2, size=n)]  # the draws of rng.choice([-1.0, 1.0]), without its overhead


def search_walk(p: Perception, walking: np.ndarray, front_ir: list[int] | np.ndarray, turn_steps: np.ndarray,
                turn_sign: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Random walk of the `walking` robots: straight ahead; on an obstacle in front, turn on the spot for a random
    while (updates `turn_steps` and `turn_sign` in place)."""
    starts, signs = search_turn_draws(rng, p.n)
    blocked = walking & (turn_steps == 0) & (p.ir[:, front_ir].max(axis=1) > OBSTACLE_IR)
    turn_steps[blocked] = starts[blocked]
    turn_sign[blocked] = signs[blocked]
    turning = walking & (turn_steps > 0)
    turn_steps[turning] -= 1
    return np.where(turning[:, None], turn_on_spot(turn_sign), go_straight(p.n))


def has_successor(p: Perception, follow: np.ndarray) -> np.ndarray:
    """(n,) a member behind `follow` sees one of the colour after its own within SUCCESSOR_DISTANCE (no tail)."""
    return p.distance_to(next_led(next_led(follow))) < SUCCESSOR_DISTANCE


def hold_chain(p: Perception, follow: np.ndarray, params: ControllerParams = DEFAULT_PARAMS) -> np.ndarray:
    """A member behind a robot showing `follow`: chain spacing to it, alignment with a successor (Fig. 3b), and a
    tail that sees the prey leans towards it."""
    to_previous = p.toward(follow)
    vectors = keep_distance(to_previous, p.distance_to(follow), params)
    successor = next_led(next_led(follow))
    has_next = has_successor(p, follow)
    vectors += np.where(has_next[:, None], align(to_previous, p.toward(successor), params.align_gain), 0.0)
    leaning = ~has_next & p.seen[:, RED]
    return vectors + np.where(leaning[:, None], approach(p.direction[:, RED], params.tail_prey_pull), 0.0)
