"""The env's global state: the true world as one flat float32 vector, for centralised critics and evaluation.

Laid out by `chainenv.layout.StateLayout`. The controller and learned actors never read it; they see only their
observations (`chainenv.sensors`).
"""

from __future__ import annotations

import numpy as np

from chainenv.config import ChainEnvConfig
from chainenv.layout import StateLayout
from chainenv.world import WorldState, range_bounds


def state_layout_for(config: ChainEnvConfig) -> StateLayout:
    """The state layout of envs built from `config`."""
    return StateLayout(n_robots=config.n_robots)


def state_bounds(config: ChainEnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """Per-element low and high of the state vector, for the env's `state_space` Box.

    Positions (robots, nest, prey) lie in the arena; velocities and spins have no bound (collisions may push); the
    perception ranges lie within the config's draw bounds (a hand-placed scene is held to the same ones).
    """
    layout = state_layout_for(config)
    low = np.zeros(layout.size, dtype=np.float32)
    high = np.ones(layout.size, dtype=np.float32)
    robot_low, robot_high = layout.robot_view(low), layout.robot_view(high)  # views: (n, robot_size)
    h = config.half_size
    for name, (lo, hi) in (("position", (-h, h)), ("heading", (-1.0, 1.0)), ("velocity", (-np.inf, np.inf)),
                           ("spin", (-np.inf, np.inf))):
        robot_low[:, layout.robot_field(name)], robot_high[:, layout.robot_field(name)] = lo, hi
    robot_low[:, layout.robot_field("ranges")], robot_high[:, layout.robot_field("ranges")] = range_bounds(config)
    for name, (lo, hi) in (("nest", (-h, h)), ("prey", (-h, h)), ("time", (0.0, np.inf)),
                           ("path_held", (0.0, np.inf))):
        low[layout.field(name)], high[layout.field(name)] = lo, hi
    return low, high


def global_state(state: WorldState, has_path: bool, path_held: float) -> np.ndarray:
    """The flat state vector (StateLayout) of `state`; `path_held` = seconds the current path has held (0: none)."""
    layout = state_layout_for(state.config)
    out = np.zeros(layout.size, dtype=np.float32)
    robots = layout.robot_view(out)  # view: (n, robot_size)
    robots[:, layout.robot_field("position")] = state.positions
    robots[:, layout.robot_field("heading")] = np.stack([np.cos(state.headings), np.sin(state.headings)], axis=1)
    robots[:, layout.robot_field("velocity")] = state.velocities
    robots[:, layout.robot_field("spin")] = state.spins[:, None]
    robots[np.arange(state.n_robots), layout.robot_field("led").start + state.leds] = 1.0
    robots[:, layout.robot_field("ranges")] = state.ranges
    out[layout.field("nest")] = state.nest
    if state.prey is not None:
        out[layout.field("prey")] = state.prey
        out[layout.field("has_prey")] = 1.0
    out[layout.field("time")] = state.time
    out[layout.field("path")] = float(has_path)
    out[layout.field("path_held")] = path_held
    return out
