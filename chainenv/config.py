"""The one frozen, validated parameter set of a chainenv world (SPEC sections 1-3).

Every number of the model lives here, with the paper section or SPEC line it comes from. The env takes a
`ChainEnvConfig` whole or field by field; `make_config` rejects unknown keyword arguments and names the nearest
valid field, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import Any

REWARD_SCHEMES = ("sparse", "shaped")
MAX_COUNT = 1000
"""Upper bound of the count fields that size arrays or loops per step (ir_count, blobs_per_colour,
physics_substeps): far above any sensible model, low enough that a typo is refused instead of exhausting memory."""
MAX_SUBSTEP_TRAVEL = 0.25
"""Most a robot may move in one physics step at full speed, in robot radii (the paper's model: 0.002 m = 0.033):
beyond it pymunk misses collisions and robots pass through each other and the walls."""


def _doc(text: str, **kwargs: Any) -> Any:
    """A dataclass field whose help text is kept in its metadata (read by the CLI and docs)."""
    return field(metadata={"help": text}, **kwargs)


@dataclass(frozen=True)
class ChainEnvConfig:
    """Arena, robot, sensor, task and reward parameters. Units: metres, seconds, radians, kilograms."""

    # --- task (paper 5.1, SPEC 1) ---
    n_robots: int = _doc("number of s-bots N (paper: 5, 10, 15, 20)", default=10)
    prey_distance: float | None = _doc(
        "nest-to-prey distance D, centre to centre; None = no prey (Fig. 6 exploration runs)", default=1.8
    )
    max_cycles: int = _doc("control steps before truncation (10,000 s / 0.12 s = 83,334)", default=83334)
    success_hold_time: float = _doc("seconds a path must hold for success (paper 5.1)", default=100.0)
    path_prey_gap: float = _doc("largest surface-to-surface gap between last chain robot and prey (SPEC 4)", default=0.30)
    # --- world (SPEC 1) ---
    arena_size: float = _doc("side of the square arena, centred on the origin", default=5.0)
    control_dt: float = _doc("seconds per control step = one env step (paper 4, footnote 1)", default=0.12)
    physics_substeps: int = _doc("pymunk sub-steps per control step (12 x 10 ms)", default=12)
    nest_diameter: float = _doc("diameter of the nest cylinder (s-toy, paper 3)", default=0.20)
    prey_diameter: float = _doc("diameter of the prey cylinder (s-toy, paper 3)", default=0.20)
    # --- robot (paper 3, SPEC 1) ---
    robot_diameter: float = _doc("s-bot diameter (paper 3)", default=0.12)
    robot_mass: float = _doc("s-bot mass (paper 3: about 700 g)", default=0.7)
    wheel_base: float = _doc("distance between the two treels (SPEC: pick within 0.08-0.12)", default=0.10)
    max_speed: float = _doc("treel speed at wheel command 1.0, m/s (SPEC: pick within 0.15-0.30)", default=0.20)
    # --- IR proximity sensors (paper 3, SPEC 2) ---
    ir_count: int = _doc("proximity sensors evenly spaced around the turret (paper 3)", default=15)
    ir_range: float = _doc("IR range from the robot's surface", default=0.15)
    ir_noise: float = _doc("std of the additive Gaussian noise on a non-zero IR reading", default=0.02)
    # --- camera (paper 3, SPEC 2) ---
    red_range_min: float = _doc("lower bound of a robot's red (prey) range draw", default=0.70)
    red_range_max: float = _doc("upper bound of a robot's red (prey) range draw", default=0.90)
    led_range_min: float = _doc("lower bound of a robot's blue/green/yellow range draws", default=0.35)
    led_range_max: float = _doc("upper bound of a robot's blue/green/yellow range draws", default=0.60)
    blobs_per_colour: int = _doc("K nearest blobs per colour in the observation", default=4)
    camera_precise_distance: float = _doc("distances up to this are precise; beyond only coarse (paper 3)", default=0.30)
    camera_coarse_bin: float = _doc("width of the distance bins beyond the precise distance", default=0.15)
    camera_distance_noise: float = _doc("std of the Gaussian noise on a precise blob distance", default=0.005)
    camera_bearing_noise: float = _doc("std of the Gaussian noise on a blob bearing, radians", default=0.035)
    # --- reward (docs/model.md) ---
    reward: str = _doc("team reward scheme: 'sparse' (bonus + path signal) or 'shaped' (adds potential shaping)",
                       default="sparse")
    success_bonus: float = _doc("team reward at the step the trial succeeds", default=10.0)
    path_step_reward: float = _doc("team reward per step while a path exists", default=0.01)
    shaping_scale: float = _doc("weight of the potential-based shaping term ('shaped' only)", default=1.0)
    shaping_gamma: float = _doc("discount in the shaping term gamma*phi' - phi; match the learner's gamma",
                                default=0.99)

    def __post_init__(self) -> None:
        _check_types(self)
        positive = ("max_cycles", "success_hold_time", "arena_size", "control_dt", "physics_substeps",
                    "nest_diameter", "prey_diameter", "robot_diameter", "robot_mass", "wheel_base", "max_speed",
                    "ir_count", "ir_range", "red_range_min", "led_range_min", "blobs_per_colour",
                    "camera_precise_distance", "camera_coarse_bin")
        for name in positive:
            _require(getattr(self, name) > 0, name, getattr(self, name), "must be > 0")
        non_negative = ("path_prey_gap", "ir_noise", "camera_distance_noise", "camera_bearing_noise",
                        "success_bonus", "path_step_reward", "shaping_scale")
        for name in non_negative:
            _require(getattr(self, name) >= 0, name, getattr(self, name), "must be >= 0")
        _require(self.n_robots >= 1, "n_robots", self.n_robots, "must be >= 1")
        for name in ("ir_count", "blobs_per_colour", "physics_substeps"):
            _require(getattr(self, name) <= MAX_COUNT, name, getattr(self, name), f"must be <= {MAX_COUNT}")
        _require(self.physics_dt > 0, "control_dt", self.control_dt,
                 f"/ physics_substeps ({self.physics_substeps}) gives a physics step of 0 s")
        travel = self.max_speed * self.physics_dt
        _require(travel <= MAX_SUBSTEP_TRAVEL * self.robot_radius, "max_speed", self.max_speed,
                 f"with control_dt = {self.control_dt!r} and physics_substeps = {self.physics_substeps} moves a "
                 f"robot {travel:.3g} m per physics step, over {MAX_SUBSTEP_TRAVEL:g} x robot_diameter / 2 "
                 f"({MAX_SUBSTEP_TRAVEL * self.robot_radius:.3g} m): collisions would be missed")
        moment = self.robot_mass * self.robot_radius * self.robot_radius / 2
        _require(0 < moment < math.inf, "robot_diameter", self.robot_diameter,
                 f"with robot_mass = {self.robot_mass!r} gives a robot moment of inertia {moment!r}; "
                 "it must be > 0 and finite")
        _require(0 <= self.shaping_gamma <= 1, "shaping_gamma", self.shaping_gamma, "must lie in [0, 1]")
        _require(self.red_range_max >= self.red_range_min, "red_range_max", self.red_range_max,
                 f"must be >= red_range_min ({self.red_range_min})")
        _require(self.led_range_max >= self.led_range_min, "led_range_max", self.led_range_max,
                 f"must be >= led_range_min ({self.led_range_min})")
        _require(self.reward in REWARD_SCHEMES, "reward", self.reward, f"must be one of {REWARD_SCHEMES}")
        half_free = self.half_size - self.nest_radius
        _require(half_free > self.robot_diameter, "arena_size", self.arena_size,
                 f"leaves no room around the nest (nest_diameter = {self.nest_diameter!r}, "
                 f"robot_diameter = {self.robot_diameter!r})")
        if self.prey_distance is not None:
            _check_prey_distance(self)
        # products, not **: a huge float squared must give inf, not OverflowError
        free_area = self.arena_size * self.arena_size - math.pi * (self.nest_radius * self.nest_radius
                                                                   + self.prey_radius * self.prey_radius)
        try:
            robot_area = self.n_robots * math.pi * self.robot_radius * self.robot_radius
        except OverflowError:  # an int n_robots beyond float range
            robot_area = math.inf
        _require(robot_area <= 0.3 * free_area, "n_robots", self.n_robots,
                 f"robots would cover over 30 % of the free arena ({self.arena_size} m square)")

    # Derived quantities, named so that no module recomputes them in its own way.
    @property
    def half_size(self) -> float:
        return self.arena_size / 2

    @property
    def robot_radius(self) -> float:
        return self.robot_diameter / 2

    @property
    def nest_radius(self) -> float:
        return self.nest_diameter / 2

    @property
    def prey_radius(self) -> float:
        return self.prey_diameter / 2

    @property
    def has_prey(self) -> bool:
        return self.prey_distance is not None

    @property
    def physics_dt(self) -> float:
        return self.control_dt / self.physics_substeps

    def replace(self, **changes: Any) -> ChainEnvConfig:
        """A copy with some fields changed (validated like a new config; unknown names are refused)."""
        return make_config(self, **changes)


def _check_types(config: ChainEnvConfig) -> None:
    """Refuse a value of the wrong type, naming the field (bools are not numbers here).

    An int given for a float field is stored as float (so that no kernel receives a Python int too large for int64).
    """
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if f.name == "prey_distance" and value is None:
            continue
        if f.name == "reward":
            ok = isinstance(value, str)
        elif isinstance(f.default, int):
            ok = isinstance(value, int) and not isinstance(value, bool)
        else:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        expected = "str" if f.name == "reward" else type(f.default).__name__
        if not ok:
            raise ValueError(f"config field {f.name!r}: expected {expected}, got {value!r} ({type(value).__name__})")
        if expected == "float" and isinstance(value, int):
            try:
                value = float(value)
            except OverflowError:
                value = math.inf
            if math.isfinite(value):
                object.__setattr__(config, f.name, value)  # frozen: the one sanctioned write, during validation
        if isinstance(value, float):
            _require(math.isfinite(value), f.name, value, "must be finite")


def _check_prey_distance(config: ChainEnvConfig) -> None:
    """D must keep the prey clear of the nest and fully inside the arena in at least one direction."""
    d = config.prey_distance
    min_d = config.nest_radius + config.prey_radius
    _require(d > min_d, "prey_distance", d, f"must exceed {min_d:g} m so the prey does not overlap the nest "
             f"(nest_diameter = {config.nest_diameter!r}, prey_diameter = {config.prey_diameter!r})")
    max_d = (config.half_size - config.prey_radius) * math.sqrt(2)
    _require(d <= max_d, "prey_distance", d,
             f"does not fit the {config.arena_size} m arena: at most {max_d:.3f} m (towards a corner)")


def _require(ok: bool, name: str, value: Any, why: str) -> None:
    if not ok:
        raise ValueError(f"config field {name!r} = {value!r} {why}")


def field_names() -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(ChainEnvConfig))


def make_config(base: ChainEnvConfig | None = None, **changes: Any) -> ChainEnvConfig:
    """Build a config from `base` (or the defaults) and keyword changes; unknown names raise ValueError."""
    names = field_names()
    for key in changes:
        if key not in names:
            close = difflib.get_close_matches(key, names, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ValueError(f"unknown config field {key!r}{hint}")
    return dataclasses.replace(base or ChainEnvConfig(), **changes)
