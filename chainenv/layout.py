"""Named layouts of the observation, action and global-state vectors, and the colour vocabulary (SPEC 2-3).

Code reads `obs[layout.ir]` or `layout.blob_view(obs, "red")` instead of magic indices. The layouts work on one
vector (shape (size,)) and on a stack of them (shape (..., size)).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class Led(IntEnum):
    """What an s-bot's LED ring shows. The chain colours blue, green, yellow are chain positions 0, 1, 2."""

    OFF = 0
    BLUE = 1
    GREEN = 2
    YELLOW = 3


CAMERA_COLOURS = ("red", "blue", "green", "yellow")
"""Colours the camera tells apart: red is the prey, the others are LED colours (the nest shows blue)."""

LED_NAMES = tuple(led.name.lower() for led in Led)
N_CHAIN_COLOURS = 3


def chain_led(position: np.ndarray | int) -> np.ndarray | int:
    """LED that a robot at chain position `position` shows: blue, green, yellow, repeating (nest = position 0)."""
    return position % N_CHAIN_COLOURS + 1


def next_led(led: np.ndarray | int) -> np.ndarray | int:
    """LED of the next chain position after a robot that shows chain LED `led` (blue -> green -> yellow -> blue)."""
    return chain_led(led)  # LED value = position + 1, so position(led) + 1 = led


# Offsets inside one blob record.
BLOB_COS, BLOB_SIN, BLOB_DISTANCE, BLOB_VALID = range(4)
BLOB_FIELDS = 4
FRONT_IR_HALF_ANGLE = 50.0
"""Degrees either side of straight ahead within which an IR sensor counts as a front sensor (docs/model.md)."""


@dataclass(frozen=True)
class ObservationLayout:
    """Where each part of a robot's flat observation lies.

    [IR (ir_count)] [red blobs] [blue blobs] [green blobs] [yellow blobs] [own LED one-hot (4)]
    Each colour holds K blob records (cos bearing, sin bearing, distance, valid), nearest first; invalid records are
    all zero. The bearing is relative to the robot's heading, counter-clockwise positive.
    """

    ir_count: int
    blobs_per_colour: int

    @property
    def ir(self) -> slice:
        return slice(0, self.ir_count)

    @property
    def ir_angles(self) -> np.ndarray:
        """Direction of each IR sensor relative to the heading, radians (ir_count,): sensor 0 ahead, then CCW."""
        return 2 * np.pi * np.arange(self.ir_count) / self.ir_count

    @property
    def ir_directions(self) -> np.ndarray:
        """Unit vector of each IR sensor in the robot's frame (x ahead, y left), shape (ir_count, 2)."""
        angles = self.ir_angles
        return np.stack([np.cos(angles), np.sin(angles)], axis=1)

    @property
    def front_ir(self) -> np.ndarray:
        """Indices of the IR sensors within FRONT_IR_HALF_ANGLE of straight ahead, right to left (int64).

        For 15 sensors (24 degrees apart) these are 13, 14, 0, 1, 2; for 8 (45 degrees apart) 7, 0, 1.
        """
        ahead = np.angle(np.exp(1j * self.ir_angles))  # wrapped to (-pi, pi]
        front = np.flatnonzero(np.abs(ahead) <= np.radians(FRONT_IR_HALF_ANGLE) + 1e-9)
        return front[np.argsort(ahead[front], kind="stable")].astype(np.int64)

    def blobs(self, colour: str) -> slice:
        """Slice of the K flat blob records of `colour` ('red', 'blue', 'green' or 'yellow')."""
        if colour not in CAMERA_COLOURS:
            raise ValueError(f"unknown camera colour {colour!r}; expected one of {CAMERA_COLOURS}")
        width = self.blobs_per_colour * BLOB_FIELDS
        start = self.ir_count + CAMERA_COLOURS.index(colour) * width
        return slice(start, start + width)

    def blob_view(self, obs: np.ndarray, colour: str) -> np.ndarray:
        """Blob records of `colour` as an array of shape (..., K, 4)."""
        return obs[..., self.blobs(colour)].reshape(*obs.shape[:-1], self.blobs_per_colour, BLOB_FIELDS)

    @property
    def own_led(self) -> slice:
        start = self.ir_count + len(CAMERA_COLOURS) * self.blobs_per_colour * BLOB_FIELDS
        return slice(start, start + len(Led))

    @property
    def size(self) -> int:
        return self.own_led.stop

    def led_of(self, obs: np.ndarray) -> np.ndarray:
        """The LED (as `Led` values) each observation says its robot shows."""
        return np.argmax(obs[..., self.own_led], axis=-1)


ROBOT_STATE_FIELDS = (("position", 2), ("heading", 2), ("velocity", 2), ("spin", 1), ("led", len(Led)),
                      ("ranges", len(CAMERA_COLOURS)))
"""One robot's record in the global state: (name, width), in order."""
WORLD_STATE_FIELDS = (("nest", 2), ("prey", 2), ("has_prey", 1), ("time", 1), ("path", 1), ("path_held", 1))
"""The fields after the robots' records: (name, width), in order."""


@dataclass(frozen=True)
class StateLayout:
    """Where each part of the env's global state (`ChainEnv.state()`) lies: the true world, for critics.

    [robot 0 record] ... [robot n-1 record] [nest (2)] [prey (2)] [has_prey] [time] [path] [path_held]
    One robot's record, in the world frame: position (x, y, m), heading (cos, sin), velocity (vx, vy, m/s),
    spin (rad/s, counter-clockwise positive), led (one-hot (4), `Led` order), ranges (perception range per
    camera colour (4), CAMERA_COLOURS order, m). Then nest (x, y); prey (x, y), (0, 0) in the no-prey mode;
    has_prey (1 or 0); time (simulated seconds since reset); path (1 while a path exists); path_held (seconds
    the current path has held, 0 without one).
    """

    n_robots: int

    @property
    def robot_size(self) -> int:
        return sum(width for _, width in ROBOT_STATE_FIELDS)

    def robot_field(self, name: str) -> slice:
        """Slice of field `name` inside one robot's record (see ROBOT_STATE_FIELDS)."""
        return _field_slice(ROBOT_STATE_FIELDS, name, 0)

    @property
    def robots(self) -> slice:
        """Slice of all robots' records in the flat state."""
        return slice(0, self.n_robots * self.robot_size)

    def robot_view(self, state: np.ndarray, name: str | None = None) -> np.ndarray:
        """The robots' records as (..., n_robots, robot_size), or one field of them as (..., n_robots, width)."""
        records = state[..., self.robots].reshape(*state.shape[:-1], self.n_robots, self.robot_size)
        return records if name is None else records[..., self.robot_field(name)]

    def field(self, name: str) -> slice:
        """Slice of world field `name` in the flat state (see WORLD_STATE_FIELDS)."""
        return _field_slice(WORLD_STATE_FIELDS, name, self.robots.stop)

    @property
    def size(self) -> int:
        return self.robots.stop + sum(width for _, width in WORLD_STATE_FIELDS)


def _field_slice(fields: tuple[tuple[str, int], ...], name: str, start: int) -> slice:
    for field_name, width in fields:
        if field_name == name:
            return slice(start, start + width)
        start += width
    raise ValueError(f"unknown state field {name!r}; expected one of {tuple(f for f, _ in fields)}")


class ActionLayout:
    """A robot's action: Box(-1, 1, (6,)) = left and right wheel speed (fraction of max speed), then one score
    per LED state (off, blue, green, yellow); the LED shows the argmax."""

    left = 0
    right = 1
    wheels = slice(0, 2)
    led_scores = slice(2, 2 + len(Led))
    size = 2 + len(Led)


ACTION_LAYOUT = ActionLayout()


def make_action(left: float, right: float, led: int | str | Led) -> np.ndarray:
    """Build one robot's action vector from wheel speeds in [-1, 1] and an LED (a `Led`, its value or its name)."""
    led_index = _led_index(led)
    action = np.zeros(ACTION_LAYOUT.size, dtype=np.float32)
    action[ACTION_LAYOUT.left] = left
    action[ACTION_LAYOUT.right] = right
    action[ACTION_LAYOUT.led_scores] = -1.0
    action[ACTION_LAYOUT.led_scores.start + led_index] = 1.0
    return action


def make_actions(wheels: np.ndarray, leds: np.ndarray) -> np.ndarray:
    """Vectorised `make_action`: wheels (n, 2) and LED values (n,) -> actions (n, 6)."""
    wheels = np.asarray(wheels, dtype=np.float32)
    leds = np.asarray(leds, dtype=np.int64)
    actions = np.full((len(leds), ACTION_LAYOUT.size), -1.0, dtype=np.float32)
    actions[:, ACTION_LAYOUT.wheels] = wheels
    actions[np.arange(len(leds)), ACTION_LAYOUT.led_scores.start + leds] = 1.0
    return actions


def _led_index(led: int | str | Led) -> int:
    if isinstance(led, str):
        if led.lower() not in LED_NAMES:
            raise ValueError(f"unknown LED {led!r}; expected one of {LED_NAMES}")
        return LED_NAMES.index(led.lower())
    value = int(led)
    if value not in range(len(Led)):
        raise ValueError(f"unknown LED {led!r}; expected 0..{len(Led) - 1} or one of {LED_NAMES}")
    return value
