"""B envs of one N stepped with external wheel + LED actions in compiled code: `ChainEnv`'s episode at array level.

`BatchEnv` is what a vectorised learner needs from the batched engine (`chainenv.batch`): `reset(b, seed)` lays env
b out as `ChainEnv.reset(seed=...)` does, later resets continue the env's own layout stream as `ChainEnv.reset()`
does; `step(actions)` advances every env by one control step in one compiled call (the actions' split, physics,
the path test and success, the team reward of `chainenv.reward`, sparse or shaped, and the next observation) and
returns the rewards and each env's status (running, succeeded, truncated); `infos()` gives each env's info dict. An
env that ends stays as it ended (its observation is the terminal one) until it is reset.

The physics is the engine's own contact model (docs/engine-validation.md): contact-free motion is pymunk's to
rounding; with contacts trajectories part from the env's, and agree in distribution. Sensor noise comes from the
engine's per-env stream, not numpy's, so noisy observations differ from the env's draw by draw.

numba's cache does not see changes to the kernels called here from other modules, so this module's kernels are
closures over a digest of their sources (`batch_kernels.source_digest`), as in `batch_kernels` and
`evaluation.engine_kernels`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numba
import numpy as np

from chainenv import batch_kernels as bk
from chainenv import kernels
from chainenv.batch import BatchWorld
from chainenv.config import ChainEnvConfig
from chainenv.env import NO_ROBOT, NOT_YET, _check_reset_arguments
from chainenv.layout import ACTION_LAYOUT
from chainenv.scene import check_scene
from chainenv.world import draw_ranges

_jit = numba.njit(cache=True, nogil=True)

RUNNING, SUCCEEDED, TRUNCATED = 0, 1, 2  # an env's status after a step
NOT_STARTED = -1  # the status of an env that was never reset
REWARD_NAMES = ("path_step_reward", "success_bonus", "shaped", "shaping_scale", "shaping_gamma")
PATH_STEP, BONUS, SHAPED, SCALE, GAMMA = range(5)  # positions in the reward parameters, REWARD_NAMES order
DEPENDENCY_DIGEST = bk.source_digest(kernels, bk)


def _build(digest: int) -> None:
    """Define the kernels as closures over `digest`; they find each other as module globals (see
    `evaluation.engine_kernels._build`)."""
    global reach_potential, begin, env_step, step_all

    @_jit
    def reach_potential(w: tuple, b: int, prey_distance: float) -> float:
        """`reward.reach_potential` of env b: 1 - (distance from the prey to the nest or the nearest member of a
        nest-rooted chain) / D, clipped to [0, 1]; 0 without a prey. Needs `track_path`'s depths of this state."""
        _ = digest
        if not w[7][b]:
            return 0.0
        prey, positions, depths = w[6][b], w[0][b], w[20][b]
        nearest = math.hypot(0.0 - prey[0], 0.0 - prey[1])  # the nest, at the origin
        for i in range(positions.shape[0]):
            if depths[i] > 0:
                nearest = min(nearest, math.hypot(positions[i, 0] - prey[0], positions[i, 1] - prey[1]))
        return min(max(1.0 - nearest / prey_distance, 0.0), 1.0)

    @_jit
    def begin(w: tuple, b: int, params: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray, obs: np.ndarray,
              sense: tuple, episode: tuple) -> None:
        """Start the episode laid out in env b as `ChainEnv.reset` does: the path test at time 0, the shaping
        potential, the first observation."""
        _ = digest
        _, potential, prey_distance, _ = episode
        bk.track_path(w, b, params)
        potential[b] = reach_potential(w, b, prey_distance[b])
        bk.observe(w, b, params, ir_offsets, high, obs[b], sense)

    @_jit
    def env_step(w: tuple, b: int, actions: np.ndarray, params: np.ndarray, ir_offsets: np.ndarray,
                 high: np.ndarray, obs: np.ndarray, sense: tuple, phys: tuple, episode: tuple,
                 wheels: np.ndarray) -> tuple[float, int]:
        """One control step of env b as `ChainEnv.step`: finite actions (n, 6) float64 -> (team reward, status).

        episode: the reward parameters (REWARD_NAMES), and per env the shaping potential, D (nan without prey) and
        the step of truncation (`max_cycles`). wheels: (n, 2) work array."""
        _ = digest
        rp, potential, prey_distance, max_steps = episode
        kernels.split_actions(actions, wheels, w[8][b])
        bk.physics_step(w, b, wheels, params, phys)
        succeeded = bk.track_path(w, b, params)
        reward = rp[PATH_STEP] * (1.0 if w[19][b] > 0 else 0.0) + rp[BONUS] * (1.0 if succeeded else 0.0)
        if rp[SHAPED] > 0.0:  # TeamReward: potential-based shaping, phi = 0 at termination
            phi = 0.0 if succeeded else reach_potential(w, b, prey_distance[b])
            reward += rp[SCALE] * (rp[GAMMA] * phi - potential[b])
            potential[b] = phi
        bk.observe(w, b, params, ir_offsets, high, obs[b], sense)
        if succeeded:
            return reward, SUCCEEDED
        if w[14][b] >= max_steps[b]:
            return reward, TRUNCATED
        return reward, RUNNING

    @_jit
    def step_all(w: tuple, actions: np.ndarray, params: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray,
                 obs: np.ndarray, sense: tuple, phys: tuple, episode: tuple, wheels: np.ndarray,
                 rewards: np.ndarray, status: np.ndarray) -> None:
        """`env_step` for every env b with actions[b] (B, n, 6); rewards (B,) and status (B,) written."""
        _ = digest
        for b in range(actions.shape[0]):
            rewards[b], status[b] = env_step(w, b, actions[b], params, ir_offsets, high, obs, sense, phys, episode,
                                             wheels)


_build(DEPENDENCY_DIGEST)


def check_same_shape(configs: Sequence[ChainEnvConfig]) -> None:
    """Refuse, naming the field and the env, configs that differ in anything but the prey distance (one batch
    holds one N and one set of sensor, physics and reward settings)."""
    if not configs:
        raise ValueError("configs is empty: a batch needs at least one env")
    first = configs[0]
    for j, config in enumerate(configs):
        if not isinstance(config, ChainEnvConfig):
            raise ValueError(f"configs[{j}] is a {type(config).__name__}, not a chainenv.ChainEnvConfig")
        for f in dataclasses.fields(ChainEnvConfig):
            if f.name != "prey_distance" and getattr(config, f.name) != getattr(first, f.name):
                what = "N" if f.name == "n_robots" else f.name
                raise ValueError(f"configs[{j}] has {f.name} = {getattr(config, f.name)!r}, configs[0] has "
                                 f"{getattr(first, f.name)!r}: the envs of one batch share every field but "
                                 f"prey_distance (one {what})")


class BatchEnv:
    """One env per config (the same N and settings; D may differ), as batch arrays stepped in compiled code."""

    def __init__(self, configs: Sequence[ChainEnvConfig]) -> None:
        configs = list(configs)
        check_same_shape(configs)
        self.configs = configs
        self.size = len(configs)
        self.n_robots = configs[0].n_robots
        self.world = BatchWorld(configs[0], self.size)
        self.layout = self.world.layout
        first = configs[0]
        self.episode = (np.array([float(first.path_step_reward), float(first.success_bonus),
                                  float(first.reward == "shaped"), float(first.shaping_scale),
                                  float(first.shaping_gamma)]),
                        np.zeros(self.size),  # (B,) shaping potential of the current state
                        np.array([math.nan if c.prey_distance is None else c.prey_distance for c in configs]),
                        np.array([c.max_cycles for c in configs], dtype=np.int64))
        self.rewards = np.zeros(self.size)  # (B,) of the last step
        self.status = np.full(self.size, NOT_STARTED, dtype=np.int64)  # (B,)
        self.wheels = np.zeros((self.n_robots, 2))
        self._streams: list[np.random.Generator | None] = [None] * self.size  # each env's layout stream

    @property
    def obs(self) -> np.ndarray:
        """(B, n, layout.size) float32: every env's current observations (the terminal ones of an ended env)."""
        return self.world.obs

    def set_max_cycles(self, b: int, max_cycles: int) -> None:
        """Env b truncates at step `max_cycles` from now on (`ChainEnv.max_cycles`'s setter), validated."""
        self.configs[b] = self.configs[b].replace(max_cycles=max_cycles)
        self.episode[3][b] = self.configs[b].max_cycles

    def reset(self, b: int, seed: int | None = None, options: dict | None = None) -> None:
        """Start a new episode in env b, as `ChainEnv.reset(seed, options)`: a seed restarts the env's layout
        stream, None continues it; options={"scene": Scene} places the robots by hand (checked as the env
        checks it). The noise stream of the episode comes from the layout stream's second child."""
        _check_reset_arguments(seed, options)
        if seed is not None or self._streams[b] is None:
            self._streams[b] = np.random.default_rng(seed)
        layout_rng, noise_rng = self._streams[b].spawn(2)  # ChainEnv.reset: layout, then the episode's noise
        noise = noise_rng.bit_generator.seed_seq.generate_state(4, dtype=np.uint64)
        config = self.configs[b]
        scene = (options or {}).get("scene")
        if scene is None:
            self.world.lay_out(b, layout_rng, config.prey_distance, noise)
        else:
            drawn = draw_ranges(config, layout_rng) if scene.ranges is None else None
            self.world.place(b, *check_scene(scene, config, drawn), noise)
        self.status[b] = RUNNING
        w = self.world
        begin(w.arrays, b, w.params, w.ir_offsets, w.high, w.obs, w.sense, self.episode)

    def check_actions(self, actions: np.ndarray) -> np.ndarray:
        """actions (B, n, 6) as a contiguous float64 array; a wrong shape or a non-finite action is refused,
        naming the env and the robot (slot = env x n + robot, as the VecEnv numbers them)."""
        actions = np.asarray(actions)
        expected = (self.size, self.n_robots, ACTION_LAYOUT.size)
        if actions.shape != expected or actions.dtype.kind not in "biuf":
            raise ValueError(f"actions of shape {actions.shape} ({actions.dtype}): expected numbers of shape "
                             f"{expected} ({self.size} envs x {self.n_robots} robots x wheels and LED scores)")
        matrix = np.ascontiguousarray(actions, dtype=np.float64)
        finite = np.isfinite(matrix).all(axis=2)
        if not finite.all():
            b, i = (int(v) for v in np.argwhere(~finite)[0])
            raise ValueError(f"action of robot_{i} in env {b} (slot {b * self.n_robots + i}) is not finite: "
                             f"{matrix[b, i].tolist()}")
        return matrix

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One control step of every env with actions (B, n, 6) (wheels clipped to [-1, 1], LED = argmax, as the
        env); returns (rewards (B,), status (B,)), views that the next step overwrites. Every env must be running."""
        matrix = self.check_actions(actions)
        self.check_running()
        w = self.world
        step_all(w.arrays, matrix, w.params, w.ir_offsets, w.high, w.obs, w.sense, w.physics, self.episode,
                 self.wheels, self.rewards, self.status)
        return self.rewards, self.status

    def check_running(self) -> None:
        """Refuse a step while some env is not running (never reset, or its episode has ended)."""
        stopped = np.flatnonzero(self.status != RUNNING)
        if len(stopped):
            b = int(stopped[0])
            why = "was never reset" if self.status[b] == NOT_STARTED else "has ended its episode"
            raise RuntimeError(f"env {b} {why}; reset it before the next step")

    def infos(self) -> list[dict]:
        """Each env's info now, with `ChainEnv`'s keys and types (time, path, path_robots, path_since,
        first_path_time, completion_time; `NOT_YET` for a time not reached)."""
        f = self.world.field
        length = f("path_length")
        robots = np.where(np.arange(self.n_robots) < length[:, None], f("path"), NO_ROBOT)  # (B, n)
        times = {name: np.where(np.isnan(f(name)), NOT_YET, f(name)).tolist()
                 for name in ("path_since", "first_path_time", "completion_time")}
        return [{"time": t, "path": bool(k > 0), "path_robots": robots[b], "path_since": times["path_since"][b],
                 "first_path_time": times["first_path_time"][b], "completion_time": times["completion_time"][b]}
                for b, (t, k) in enumerate(zip(f("time").tolist(), length.tolist()))]
