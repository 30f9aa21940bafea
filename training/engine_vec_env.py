"""An SB3 `VecEnv` over the compiled, batched engine: B envs x N robots, one slot per robot, at either action level.

The conventions are `training.vec_env.ParallelVecEnv`'s, so PPO sees the same thing as on k ParallelEnv copies:
slot i is robot i % N of env i // N (robot-major); all robots of an env end together, every one of its slots then
reports `terminal_observation`, `TimeLimit.truncated` (a time-limit end) and `is_success`, plus the env's own info
keys (time, path, completion_time, ...), and the env is reset at once; `seed(s)` then `reset()` lays env j out
from seed s + j exactly as `ChainEnv.reset(seed=s + j)` does (what `PPO(..., seed=s)` does), later resets continue
each env's own streams; `set_options({"scene": Scene})` places robots by hand at the next reset. The observation
and action spaces are the env's (wheels: Box(-1, 1, (6,))) or `BehaviourActions`' (behaviours: Discrete(5)
primitives held for `decision_steps` control steps), and the reward is the env's team reward, sparse or shaped.

What differs from the env path: the physics is the engine's own contact model (contact-free motion is pymunk's to
1e-9 m, contacts are the same model but not the same bits: docs/engine-validation.md) and the sensor noise and the
primitives' draws come from the engine's own per-env streams, so a run is reproducible and agrees with the env
path in distribution, not draw by draw. There are no env objects: `get_attr` answers `config`, `max_cycles` per
env and this VecEnv's own attributes (`layout`, ...) for every slot; `set_attr` sets `max_cycles`; no rendering.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from chainenv.batch_env import RUNNING, SUCCEEDED, TRUNCATED, BatchEnv
from chainenv.config import ChainEnvConfig
from chainenv.env import ChainEnv
from policies.behaviour_kernels import BatchBehaviours
from policies.behaviour_wrapper import BehaviourActions
from policies.learned import ACTION_LEVELS, SCHEMA_PARAMS
from training.vec_env import slot_actions, slot_info, slot_seeds

class EngineVecEnv(VecEnv):
    """One env per config (one N; D may differ) in the compiled engine, as envs x N SB3 slots."""

    def __init__(self, configs: Sequence[ChainEnvConfig], action_level: str = "wheels",
                 decision_steps: int = 1, schema_params: str = "primitives", explore: str = "orbit") -> None:
        """`schema_params` (a key of `policies.learned.SCHEMA_PARAMS`) and `explore` set how the behaviours
        level's primitives move, as a model card's fields of the same names."""
        if action_level not in ACTION_LEVELS:
            raise ValueError(f"action_level {action_level!r} is not one of {ACTION_LEVELS}")
        if action_level == "wheels" and decision_steps != 1:
            raise ValueError(f"decision_steps = {decision_steps!r} needs action_level 'behaviours' (wheels: 1)")
        if schema_params not in SCHEMA_PARAMS:
            raise ValueError(f"schema_params {schema_params!r} is not one of {tuple(SCHEMA_PARAMS)}")
        self.batch = BatchEnv(configs)
        self.behaviours = (BatchBehaviours(self.batch, decision_steps, SCHEMA_PARAMS[schema_params], explore)
                           if action_level == "behaviours" else None)
        self.action_level = action_level
        self.decision_steps = decision_steps
        self.layout = self.batch.layout
        self.n_agents = self.batch.n_robots
        self.render_mode = None
        spaces = ChainEnv(self.batch.configs[0])  # the spaces of the env, and of its behaviour-level wrapper
        if self.behaviours is not None:
            spaces = BehaviourActions(spaces, decision_steps)
        agent = spaces.possible_agents[0]
        super().__init__(self.batch.size * self.n_agents, spaces.observation_space(agent),
                         spaces.action_space(agent))
        self._actions: np.ndarray | None = None

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next `reset()`: env j gets `seed + j`; returns each slot's (its env's) seed."""
        self._seeds = slot_seeds(seed, self.num_envs, self.n_agents)
        return self._seeds

    def reset(self) -> VecEnvObs:
        for b in range(self.batch.size):
            self._reset_env(b, self._seeds[b * self.n_agents], self._options[b * self.n_agents] or None)
        self._reset_seeds()
        self._reset_options()
        return self._observations()

    def _reset_env(self, b: int, seed: int | None, options: dict | None) -> None:
        self.batch.reset(b, seed, options)
        if self.behaviours is not None:
            self.behaviours.reset(b, seed)
        info = self.batch.infos()[b]
        for i in self._slots(b):
            self.reset_infos[i] = dict(info)

    def _slots(self, b: int) -> range:
        return range(b * self.n_agents, (b + 1) * self.n_agents)

    def _observations(self) -> np.ndarray:
        return self.batch.obs.reshape(self.num_envs, -1).copy()

    def step_async(self, actions: np.ndarray) -> None:
        """Keep one action per slot: wheels (envs x N, 6) numbers, behaviours (envs x N,) primitives. A wrong
        shape is refused here, a non-finite action or a choice that is no primitive at the step, naming the slot."""
        self._actions = slot_actions(actions, self.num_envs, self.action_space.shape,
                                     f"{self.batch.size} envs x {self.n_agents} robots")

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("call step_async(actions) before step_wait()")
        shape = (self.batch.size, self.n_agents, *self.action_space.shape)
        actions, self._actions = self._actions.reshape(shape), None
        if self.behaviours is None:
            rewards, status = self.batch.step(actions)
        else:
            rewards, status = self.behaviours.step(_choices(actions))
        n = self.n_agents
        obs = self.batch.obs
        infos: list[dict[str, Any]] = []
        for b, (info, state) in enumerate(zip(self.batch.infos(), status.tolist())):
            infos += [slot_info(info, state == SUCCEEDED, state == TRUNCATED, obs[b, i]) for i in range(n)]
        slot_rewards = np.repeat(rewards, n).astype(np.float32)
        dones = np.repeat(status != RUNNING, n)
        for b in np.flatnonzero(status != RUNNING).tolist():
            self._reset_env(b, None, None)
        return self._observations(), slot_rewards, dones, infos

    def close(self) -> None:
        """Nothing to release: the engine holds numpy arrays only."""

    def _envs(self, indices: VecEnvIndices) -> list[int]:
        return [i // self.n_agents for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Per slot: its env's `config` or `max_cycles`, or else this VecEnv's attribute (AttributeError if none)."""
        if attr_name == "config":
            return [self.batch.configs[b] for b in self._envs(indices)]
        if attr_name == "max_cycles":
            return [self.batch.configs[b].max_cycles for b in self._envs(indices)]
        value = getattr(self, attr_name)
        return [value] * len(self._envs(indices))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set `max_cycles` (truncation from the current step on, as `ChainEnv.max_cycles`) on the slots' envs."""
        if attr_name != "max_cycles":
            raise ValueError(f"set_attr({attr_name!r}): an engine VecEnv sets only 'max_cycles'")
        for b in dict.fromkeys(self._envs(indices)):
            self.batch.set_max_cycles(b, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        raise ValueError(f"env_method({method_name!r}): an engine VecEnv holds no env objects to call methods on")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """No slot's env is wrapped (there are no env objects)."""
        return [False] * len(self._envs(indices))


def _choices(actions: np.ndarray) -> np.ndarray:
    """Behaviour-level actions (envs, N) as int64 primitives; a non-integral or non-finite value is refused, naming
    its robot, env and slot (the range is checked by `BatchBehaviours.step`)."""
    if actions.dtype.kind in "iu":
        return actions
    if actions.dtype.kind != "f":
        raise ValueError(f"behaviour-level actions of dtype {actions.dtype}: expected integer primitives 0..4")
    bad = np.argwhere(~np.isfinite(actions) | (actions != np.round(actions)))
    if len(bad):
        b, i = (int(v) for v in bad[0])
        raise ValueError(f"action of robot_{i} in env {b} (slot {b * actions.shape[1] + i}) is "
                         f"{float(actions[b, i])}: behaviour-level actions are integer primitives 0..4")
    return actions.astype(np.int64)
