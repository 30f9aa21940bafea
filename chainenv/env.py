"""The arena as a PettingZoo ParallelEnv: N s-bots, one shared team reward, success after a path held for 100 s.

The env only glues the parts together: `World` (physics), `sensors.observe` (observations), `path.analyse_chains`
(success), `TeamReward`, `state.global_state` (the state for critics), `scene.check_scene` (hand-placed starts) and
the renderer. All robots stay alive for the whole episode; they all terminate together on success and are all
truncated at `max_cycles`. The class docstring is the env's spec.
"""

from __future__ import annotations

import numbers
from typing import Any

import gymnasium
import numpy as np
from gymnasium.spaces import Box
from gymnasium.utils import EzPickle
from pettingzoo import ParallelEnv

from chainenv import kernels
from chainenv.config import ChainEnvConfig, make_config
from chainenv.layout import ACTION_LAYOUT, ObservationLayout, StateLayout
from chainenv.path import ChainAnalysis, analyse_chains
from chainenv.reward import TeamReward
from chainenv.scene import Scene, check_scene
from chainenv.sensors import layout_for, observation_bounds, observe
from chainenv.state import global_state, state_bounds, state_layout_for
from chainenv.world import World, WorldState, draw_ranges

RENDER_MODES = ("human", "rgb_array")
SUCCESS_TOLERANCE = 1e-9  # seconds; absorbs float sums of control_dt
NOT_YET = -1.0
"""Info value of a time not reached yet (`path_since`, `first_path_time`, `completion_time`): times are >= 0."""
NO_ROBOT = -1
"""Padding of the info `path_robots` after the path's robots."""


def reached(time: float) -> float | None:
    """An info time as a float, or None where it is `NOT_YET`."""
    return None if time < 0 else float(time)


def path_of(path_robots: np.ndarray) -> tuple[int, ...] | None:
    """The info `path_robots` as a tuple of robot indices from the nest outward, or None where it holds no path."""
    robots = tuple(int(r) for r in path_robots if r != NO_ROBOT)
    return robots or None


def _check_reset_arguments(seed: Any, options: Any) -> None:
    """Refuse a seed that is not a non-negative int, or options that are not a dict with a `Scene`, by name."""
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0):
        raise ValueError(f"reset seed must be a non-negative int or None, got {seed!r} ({type(seed).__name__})")
    if options is None:
        return
    if not isinstance(options, dict):
        raise ValueError(f"reset options must be a dict or None, got {type(options).__name__}")
    scene = options.get("scene")
    if scene is not None and not isinstance(scene, Scene):
        raise ValueError(f"reset options['scene'] must be a chainenv.Scene, got {type(scene).__name__}")


class ChainEnv(ParallelEnv, EzPickle):
    """Self-organised path formation by robot chains (Nouyan & Dorigo 2006) as a ParallelEnv.

    N s-bots (`robot_0` ... `robot_{N-1}`) in a square arena with a nest at the origin and a prey at distance D
    (`config.prey_distance`; None = no prey). The team succeeds when a chain of robots showing blue, green, yellow,
    ... links the nest to the prey (a path, `chainenv.path`) and that path has held `config.success_hold_time`
    seconds. One `step` = `config.control_dt` (0.12 s) of simulated time; pymunk is the physics.

    Observation (per robot): `Box(float32, (layout.size,))`, laid out by `env.layout` (`ObservationLayout`):
        IR proximity (ir_count, 0 = nothing in range .. 1 = touching), then for each camera colour red, blue,
        green, yellow the K nearest blobs (cos bearing, sin bearing, distance m, valid), then the robot's own LED
        one-hot (4). The bearing is relative to the heading. Only what the robot senses: no world coordinates.
    Action (per robot): `Box(-1, 1, (6,), float32)` (`ACTION_LAYOUT`): left and right treel speed as fractions of
        `max_speed` (clipped to [-1, 1]), then one score per LED state off, blue, green, yellow; the LED shows the
        argmax. `chainenv.make_action(left, right, "green")` builds one. Every live robot acts every step.
    Reward: one team reward, the same for every robot (`chainenv.reward`): `config.path_step_reward` per step
        while a path exists, `config.success_bonus` at the step of success; `reward="shaped"` adds a potential term.
    Termination: all robots together, True at the step the path has held `success_hold_time` (success).
    Truncation: all robots together, True after `max_cycles` steps without success (`env.max_cycles`, which may be
        set after construction). Either way `env.agents` becomes empty; call `reset()`.
    Infos (per robot, the same dict content; every key always present with a fixed type, so clients can stack):
        time float (s since reset), path bool (a path exists now), path_robots int64 array (N,) (the path's robots
        from the nest outward, then `NO_ROBOT` = -1 padding; all -1 without a path), path_since float (when the
        current path formed), first_path_time float (when any path first formed), completion_time float (when the
        path that held formed, set at success); a time not reached yet is `NOT_YET` = -1.0 (`reached(t)` -> None).
    State (`env.state()`, `env.state_space`): the true world as a flat float32 vector laid out by
        `env.state_layout` (`StateLayout`): per robot position, heading cos/sin, velocity, spin, LED one-hot,
        perception ranges; then nest, prey, has_prey, time, path, path_held. For centralised critics and
        evaluation; the controller and learned actors see only their observations.
    Render modes: "rgb_array" ((600, 600, 3) uint8, numpy only) and "human" (a pygame window; refused at
        construction without pygame or a display).

    Array level: `reset_array()` and `step_array(actions)` run the same episode with every robot's numbers in one
        array, row i robot i's: actions (N, 6) in, observations (N, layout.size) out, one reward, terminated and
        truncated flag and info dict for the team. `reset` and `step` are their dict forms.

    The true world is also readable as objects: `env.world_state` (`WorldState`) and `env.chain_analysis`.
    """

    metadata = {"name": "chainenv_v0", "render_modes": list(RENDER_MODES), "render_fps": 25,
                "is_parallelizable": True}

    def __init__(self, config: ChainEnvConfig | None = None, render_mode: str | None = None,
                 **fields: Any) -> None:
        EzPickle.__init__(self, config=config, render_mode=render_mode, **fields)
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode {render_mode!r} is not one of {RENDER_MODES} or None")
        self.config = make_config(config, **fields)
        if render_mode == "human":
            from chainenv.render import check_human_display

            check_human_display()
        self.render_mode = render_mode
        self.layout: ObservationLayout = layout_for(self.config)
        self.state_layout: StateLayout = state_layout_for(self.config)
        self.possible_agents = [f"robot_{i}" for i in range(self.config.n_robots)]
        self.agents: list[str] = []
        low, high = observation_bounds(self.config)
        self.observation_spaces = {a: Box(low, high, dtype=np.float32) for a in self.possible_agents}
        self.action_spaces = {a: Box(-1.0, 1.0, (ACTION_LAYOUT.size,), dtype=np.float32)
                              for a in self.possible_agents}
        self.state_space = Box(*state_bounds(self.config), dtype=np.float32)
        self._rng: np.random.Generator | None = None
        self._noise_rng: np.random.Generator | None = None
        self._world: World | None = None
        self._analysis: ChainAnalysis | None = None
        self._reward = TeamReward(self.config)
        self._window = None

    @property
    def max_cycles(self) -> int:
        """Steps before truncation: `config.max_cycles`."""
        return self.config.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        """Change the truncation step (PettingZoo's `parallel_api_test` and SB3's `set_attr` set it): replaces
        `config` by a validated copy, applies from the current step on, and survives pickling."""
        self.config = self.config.replace(max_cycles=value)
        self._ezpickle_kwargs = {**self._ezpickle_kwargs, "max_cycles": self.config.max_cycles}

    # --- spaces ---
    def observation_space(self, agent: str) -> Box:
        return self.observation_spaces[self._known(agent)]

    def action_space(self, agent: str) -> Box:
        return self.action_spaces[self._known(agent)]

    def _known(self, agent: str) -> str:
        if agent not in self.observation_spaces:
            raise ValueError(f"unknown agent {agent!r}; agents are robot_0 ... robot_{self.config.n_robots - 1}")
        return agent

    # --- true state, for evaluation and rendering (controllers must not use it) ---
    @property
    def world_state(self) -> WorldState:
        """Read-only snapshot of the true state: poses, velocities, LEDs, perception ranges, nest and prey."""
        return self._require_reset().state()

    @property
    def chain_analysis(self) -> ChainAnalysis:
        """The path test's result for the current state."""
        self._require_reset()
        return self._analysis

    def state(self) -> np.ndarray:
        """The global state now: a float32 vector in `state_space`, laid out by `state_layout` (`StateLayout`)."""
        state = self._require_reset().state()
        held = state.time - self._path_since if self._path_since is not None else 0.0
        return global_state(state, self._analysis.has_path, held)

    # --- episode ---
    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Start an episode; returns (observations, infos), one entry per robot (see the class docstring).

        seed: a non-negative int fixes every random draw of the episode (layout, ranges, sensor noise); None
        continues the env's stream. options: {"scene": Scene(...)} places the robots (and prey) by hand instead of
        drawing them; the scene is checked against the config (`chainenv.scene`). The dict form of `reset_array`.
        """
        observations, info = self.reset_array(seed, options)
        return self._per_agent(observations), self._per_agent_infos(info)

    def reset_array(self, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """`reset` at the array level: returns (observations (N, layout.size) float32, row i robot i's, and the
        info dict every robot shares); the same episode as `reset` with the same arguments."""
        _check_reset_arguments(seed, options)
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        layout_rng, self._noise_rng = self._rng.spawn(2)
        scene = (options or {}).get("scene")
        self._world = World.random(self.config, layout_rng) if scene is None else self._world_from(scene, layout_rng)
        self.agents = list(self.possible_agents)
        self._steps = 0
        self._path_since: float | None = None
        self._first_path_time: float | None = None
        self._completion_time: float | None = None
        state = self._world.state()
        self._analysis = analyse_chains(state)
        self._track_path(state)
        self._reward.reset(state, self._analysis)
        observations = observe(state, self._noise_rng)  # (n, size)
        return observations, self._info(state)

    def _world_from(self, scene: Scene, rng: np.random.Generator) -> World:
        drawn = draw_ranges(self.config, rng) if scene.ranges is None else None
        return World(self.config, *check_scene(scene, self.config, drawn))

    def step(self, actions: dict) -> tuple[dict, dict, dict, dict, dict]:
        """Advance `control_dt` seconds; returns (observations, rewards, terminations, truncations, infos).

        actions: {agent: array of 6 numbers} for every robot (see the class docstring); a missing, unknown,
        misshapen, non-numeric or non-finite action is refused with a ValueError naming the agent, before
        anything moves. All robots terminate together at success, or are truncated together at `max_cycles`.
        The dict form of `step_array`: the actions stacked in agent order, the results handed to every robot.
        """
        self._require_running()
        observations, reward, terminated, truncated, info = self._advance(self._action_matrix(actions))
        agents = self.possible_agents
        return (self._per_agent(observations), dict.fromkeys(agents, reward), dict.fromkeys(agents, terminated),
                dict.fromkeys(agents, truncated), self._per_agent_infos(info))

    def step_array(self, actions: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """`step` at the array level, for callers that hold every robot's numbers in one array (`run_trial`, with
        a policy that has `act_array`): the same episode as `step` with the same actions, without the dicts.

        actions: a numeric (N, 6) array, row i robot i's action (`ACTION_LAYOUT`). Returns (observations
        (N, layout.size) float32, the team reward, terminated, truncated, the info dict every robot shares). A
        wrong shape, a non-numeric dtype or a non-finite row (named by its agent) is refused with a ValueError
        before anything moves.
        """
        self._require_running()
        return self._advance(self._checked_actions(actions))

    def _advance(self, matrix: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One control step from checked actions (float64 (n, 6), finite), returning what `step_array` returns:
        the one body under both `step` and `step_array`, each of which checks its own form of the actions."""
        wheels = np.empty((len(matrix), 2))  # clip(matrix[:, wheels], -1, 1)
        leds = np.empty(len(matrix), dtype=np.int64)  # argmax(matrix[:, led_scores], axis=1)
        kernels.split_actions(matrix, wheels, leds)
        self._world.step(wheels, leds)
        self._steps += 1
        state = self._world.state()
        self._analysis = analyse_chains(state)
        succeeded = self._track_path(state)
        reward = self._reward(state, self._analysis, succeeded)
        truncated = self._steps >= self.max_cycles and not succeeded
        observations = observe(state, self._noise_rng)  # (n, size)
        info = self._info(state)
        if succeeded or truncated:
            self.agents = []
        return observations, reward, succeeded, truncated, info

    def _track_path(self, state: WorldState) -> bool:
        """Update when the current path was first established; True once it has held for success_hold_time."""
        if not self._analysis.has_path:
            self._path_since = None
            return False
        if self._path_since is None:
            self._path_since = state.time
        if self._first_path_time is None:
            self._first_path_time = state.time
        held = state.time - self._path_since >= self.config.success_hold_time - SUCCESS_TOLERANCE
        if held and self._completion_time is None:
            self._completion_time = self._path_since
        return held

    def _checked_actions(self, actions: np.ndarray) -> np.ndarray:
        """`step_array`'s actions as a float64 (n, 6) matrix, refusing a non-array, a non-numeric dtype, a wrong
        shape or a non-finite row (naming its agent)."""
        expected = (len(self.possible_agents), ACTION_LAYOUT.size)
        if not isinstance(actions, np.ndarray):
            raise ValueError(f"actions must be a numpy array of shape {expected}, got {type(actions).__name__}")
        if actions.dtype.kind not in "biuf":
            raise ValueError(f"actions must be numeric, got dtype {actions.dtype}")
        if actions.shape != expected:
            raise ValueError(f"actions have shape {actions.shape}, expected {expected}: one row of "
                             f"{ACTION_LAYOUT.size} numbers per robot, in agent order")
        matrix = actions.astype(np.float64, copy=False)
        _refuse_non_finite(matrix, self.possible_agents)
        return matrix

    def _action_matrix(self, actions: dict) -> np.ndarray:
        """`step`'s actions as a float64 (n, 6) matrix in agent order, refusing missing, unknown, misshapen,
        non-numeric or non-finite ones by agent.

        One `np.array` over the values in agent order; only where that is not a numeric (n, 6) array are the
        agents' actions checked one by one (`_action_row`), to name the first culprit.
        """
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        agents = self.agents
        if actions.keys() != self.action_spaces.keys():
            unknown = sorted(set(actions) - set(self.possible_agents), key=str)
            if unknown:
                raise ValueError(f"actions for unknown agent(s) {unknown}")
            raise ValueError(f"no action for agent(s) {[a for a in agents if a not in actions]}; every robot acts "
                             "every step")
        values = list(actions.values()) if list(actions) == agents else [actions[a] for a in agents]
        try:
            stacked = np.array(values)
        except (ValueError, TypeError):  # a ragged nested sequence
            stacked = None
        if stacked is None or stacked.shape != (len(agents), ACTION_LAYOUT.size) or stacked.dtype.kind not in "biuf":
            return np.array([_action_row(agent, action) for agent, action in zip(agents, values)])
        matrix = stacked.astype(np.float64)
        _refuse_non_finite(matrix, agents)
        return matrix

    def _per_agent(self, observations: np.ndarray) -> dict[str, np.ndarray]:
        return dict(zip(self.possible_agents, observations))  # row views of one array, as before

    def _per_agent_infos(self, info: dict) -> dict[str, dict]:
        return {agent: dict(info) for agent in self.possible_agents}

    def _info(self, state: WorldState) -> dict:
        """Every key always, with one type each (see the class docstring); a fresh `path_robots` array per step."""
        path = self._analysis.path
        path_robots = np.full(self.config.n_robots, NO_ROBOT, dtype=np.int64)  # (n,)
        if path is not None:
            path_robots[:len(path)] = path
        return {"time": state.time, "path": self._analysis.has_path, "path_robots": path_robots,
                "path_since": _or_not_yet(self._path_since), "first_path_time": _or_not_yet(self._first_path_time),
                "completion_time": _or_not_yet(self._completion_time)}

    def _require_running(self) -> None:
        self._require_reset()
        if not self.agents:
            raise RuntimeError("the episode is over (all robots terminated or truncated); call reset()")

    def _require_reset(self) -> World:
        if self._world is None:
            raise RuntimeError("call reset() before step(), render() or reading the world state")
        return self._world

    # --- rendering ---
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        from chainenv.render import HumanWindow, render_frame

        frame = render_frame(self.world_state, self._analysis)
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            self._window = HumanWindow(fps=self.metadata["render_fps"])
        self._window.show(frame)
        return None

    def close(self) -> None:
        """Close the human window, if one is open."""
        if self._window is not None:
            self._window.close()
            self._window = None


def _or_not_yet(time: float | None) -> float:
    return NOT_YET if time is None else time


def _action_row(agent: str, action: Any) -> np.ndarray:
    """One agent's action as a float64 (6,) row, or a ValueError naming the agent: ragged, non-numeric,
    misshapen or non-finite, checked in that order."""
    try:
        raw = np.asarray(action)
    except (ValueError, TypeError) as error:  # a ragged nested sequence
        raise ValueError(f"action of {agent} is not an array of {ACTION_LAYOUT.size} numbers: "
                         f"{action!r} ({error})") from None
    if raw.dtype.kind not in "biuf":
        raise ValueError(f"action of {agent} is not numeric: {action!r}")
    row = raw.astype(np.float64)
    if row.shape != (ACTION_LAYOUT.size,):
        raise ValueError(f"action of {agent} has shape {row.shape}, expected ({ACTION_LAYOUT.size},)")
    _refuse_non_finite(row[np.newaxis], [agent])
    return row


def _refuse_non_finite(matrix: np.ndarray, agents: list[str]) -> None:
    """Raise naming the first agent whose row of the (k, 6) float64 actions is not finite (`step`, `step_array`)."""
    if not np.isfinite(matrix).all():
        row = int(np.argmin(np.isfinite(matrix).all(axis=1)))
        raise ValueError(f"action of {agents[row]} is not finite: {matrix[row].tolist()}")
