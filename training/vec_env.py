"""A native SB3 `VecEnv` over k copies of a ParallelEnv: one slot per robot, so one policy is shared by all robots.

Slot i is robot i % n of copy i // n (robot-major within each copy). All robots of a copy end their episode
together; the copy is then reset at once and every one of its slots reports `terminal_observation`,
`TimeLimit.truncated` (a time-limit end, so PPO bootstraps) and `is_success` (SB3's `rollout/success_rate`).
`seed(s)` then `reset()` resets copy j with seed s + j, which is what `PPO(..., seed=s)` does; later auto-resets
continue each copy's own random stream, so a seeded run is reproducible.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium.spaces import Box, Discrete
from pettingzoo import ParallelEnv
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn, tile_images

from policies.chain_flags import CHAIN_FLAGS, LEAVE_TESTS, NOT_HOLDING, flag_inputs, hold_memory, prey_in_reach
from policies.learned import previous_one_hot


class ParallelVecEnv(VecEnv):
    """k ParallelEnv copies made by `make_env`, as k x n SB3 slots (n = robots per copy, the same in every copy)."""

    def __init__(self, make_env: Callable[[], ParallelEnv], n_copies: int = 1) -> None:
        if n_copies < 1:
            raise ValueError(f"n_copies = {n_copies} must be at least 1")
        self.copies = [make_env() for _ in range(n_copies)]
        if len({id(env) for env in self.copies}) != n_copies:
            raise ValueError("make_env returned the same env object twice; it must build a new one per call")
        self.agents = list(self.copies[0].possible_agents)
        self.n_agents = len(self.agents)
        first = self.copies[0]
        for env in self.copies:
            spaces = [(env.observation_space(a), env.action_space(a)) for a in env.possible_agents]
            if env.possible_agents != self.agents or any(s != spaces[0] for s in spaces):
                raise ValueError("every copy must have the same agents, all with one observation and action space")
        super().__init__(n_copies * self.n_agents, first.observation_space(self.agents[0]),
                         first.action_space(self.agents[0]))
        self.metadata = {**self.metadata, "render_fps": first.metadata.get("render_fps", 30)}  # VecVideoRecorder's
        self._obs = np.zeros((self.num_envs, *self.observation_space.shape), dtype=self.observation_space.dtype)
        self._actions: np.ndarray | None = None

    def _slots(self, copy: int) -> slice:
        return slice(copy * self.n_agents, (copy + 1) * self.n_agents)

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next `reset()`: copy j gets `seed + j`; returns each slot's (its copy's) seed."""
        self._seeds = slot_seeds(seed, self.num_envs, self.n_agents)
        return self._seeds

    def reset(self) -> VecEnvObs:
        for j, env in enumerate(self.copies):
            first = j * self.n_agents
            options = {"options": self._options[first]} if self._options[first] else {}
            observations, infos = env.reset(seed=self._seeds[first], **options)
            self._store(j, observations, infos)
        self._reset_seeds()
        self._reset_options()
        return self._obs.copy()

    def _store(self, copy: int, observations: dict, infos: dict) -> None:
        """Keep a copy's fresh observations and reset infos in its slots."""
        self._obs[self._slots(copy)] = np.stack([observations[a] for a in self.agents])
        self.reset_infos[self._slots(copy)] = [dict(infos.get(a, {})) for a in self.agents]

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = slot_actions(actions, self.num_envs, self.action_space.shape,
                                     f"{len(self.copies)} copies x {self.n_agents} robots")

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("call step_async(actions) before step_wait()")
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = []
        for j, env in enumerate(self.copies):
            slots = self._slots(j)
            actions = dict(zip(self.agents, self._actions[slots]))
            observations, reward, terminated, truncated, info = env.step(actions)
            rewards[slots] = [reward[a] for a in self.agents]
            done = [terminated[a] or truncated[a] for a in self.agents]
            dones[slots] = done
            infos += [slot_info(info.get(a, {}), terminated[a], truncated[a], observations[a]) for a in self.agents]
            if all(done):
                observations, reset_infos = env.reset()
                self._store(j, observations, reset_infos)
            elif any(done):
                raise RuntimeError("robots of one copy ended their episode at different steps; "
                                   "ParallelVecEnv needs all agents to end together")
            else:
                self._obs[slots] = np.stack([observations[a] for a in self.agents])
        self._actions = None
        return self._obs.copy(), rewards, dones, infos

    def close(self) -> None:
        for env in self.copies:
            env.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        """Each slot's picture: its copy's `render()` (copies made with render_mode='rgb_array'), shared by the
        slots of one copy."""
        frames = [env.render() for env in self.copies]
        return [frames[i // self.n_agents] for i in range(self.num_envs)]

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """SB3's render, tiling one picture per copy rather than one per slot (a copy's robots share a picture);
        what `VecVideoRecorder` records."""
        if self.render_mode != "rgb_array" or mode not in (None, "rgb_array"):
            return super().render(mode)
        return tile_images([env.render() for env in self.copies])

    def _copy_indices(self, indices: VecEnvIndices) -> list[int]:
        """The copies behind some slots, each once, in order."""
        return list(dict.fromkeys(i // self.n_agents for i in self._get_indices(indices)))

    def _per_slot(self, values: dict[int, Any], indices: VecEnvIndices) -> list[Any]:
        return [values[i // self.n_agents] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of each slot's copy (one value per slot)."""
        return self._per_slot({j: getattr(self.copies[j], attr_name) for j in self._copy_indices(indices)}, indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set the attribute on the copies behind the slots (once per copy)."""
        for j in self._copy_indices(indices):
            setattr(self.copies[j], attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call the method once per copy behind the slots; each slot gets its copy's result."""
        results = {j: getattr(self.copies[j], method_name)(*method_args, **method_kwargs)
                   for j in self._copy_indices(indices)}
        return self._per_slot(results, indices)

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """Whether each slot's copy is, or wraps (through `.env`), an instance of `wrapper_class`."""
        return self._per_slot({j: _is_wrapped(self.copies[j], wrapper_class)
                               for j in self._copy_indices(indices)}, indices)


class PreviousPrimitive(VecEnvWrapper):
    """Each slot's observation followed by a one-hot of the primitive its robot chose last (zeros at its episode's
    first decision) and, when asked, the chain flags and leave tests (`policies.chain_flags`, the finished memory
    kept from the robot's own choices): the input of a model whose card says `previous_primitive` (and
    `chain_flags`, `leave_tests`), as `LearnedPolicy` builds it when it acts and `training.imitation` when it
    clones. A terminal observation gets the episode's last choice and its flags.

    The observation space is unbounded, Box(-inf, inf), as the clones' (`training.imitation`), so that PPO can
    continue a clone (SB3 refuses a model whose observation space is not the env's)."""

    def __init__(self, venv: VecEnv, chain_flags: bool = False, leave_tests: bool = False) -> None:
        if not isinstance(venv.action_space, Discrete):
            raise ValueError(f"PreviousPrimitive needs behaviour-level (Discrete) actions, not {venv.action_space}")
        size = (venv.observation_space.shape[0] + int(venv.action_space.n) + (CHAIN_FLAGS if chain_flags else 0)
                + (LEAVE_TESTS if leave_tests else 0))
        super().__init__(venv, observation_space=Box(-np.inf, np.inf, (size,), dtype=np.float32))
        self.chain_flags, self.leave_tests = chain_flags, leave_tests
        self._layout = venv.get_attr("layout", indices=0)[0] if chain_flags or leave_tests else None
        self._previous = np.full(venv.num_envs, -1, dtype=np.int64)
        self._chosen = self._previous.copy()
        self._hold = np.full(venv.num_envs, NOT_HOLDING, dtype=np.int8)  # `hold_memory` per slot
        self._observations = np.zeros((venv.num_envs, venv.observation_space.shape[0]), dtype=np.float32)
        self._prey_near = np.zeros(venv.num_envs, dtype=bool)  # at the observation the choice was made on

    def reset(self) -> VecEnvObs:
        self._previous[:] = -1
        self._hold[:] = NOT_HOLDING
        return self._with_previous(self.venv.reset())

    def step_async(self, actions: np.ndarray) -> None:
        self._chosen = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)
        if self.chain_flags:
            self._prey_near = prey_in_reach(self._observations, self._layout)
        self.venv.step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        observations, rewards, dones, infos = self.venv.step_wait()
        last = previous_one_hot(self._chosen)
        hold = hold_memory(self._hold, self._chosen, self._prey_near) if self.chain_flags else self._hold
        for i in np.flatnonzero(dones).tolist():
            terminal = infos[i].get("terminal_observation")
            if terminal is not None:
                flags = self._flags(terminal[None], hold[i:i + 1])[0]
                infos[i]["terminal_observation"] = np.concatenate([terminal, last[i], flags])
        self._previous = np.where(dones, -1, self._chosen)
        self._hold = np.where(dones, NOT_HOLDING, hold).astype(np.int8)
        return self._with_previous(observations), rewards, dones, infos

    def _with_previous(self, observations: np.ndarray) -> np.ndarray:
        self._observations = observations
        return np.concatenate([observations, previous_one_hot(self._previous), self._flags(observations, self._hold)],
                              axis=1).astype(np.float32)

    def _flags(self, observations: np.ndarray, hold: np.ndarray) -> np.ndarray:
        """(n, k) float32 flag columns of these observations with the finished memory `hold`; k = 0 when none are
        asked."""
        if not (self.chain_flags or self.leave_tests):
            return np.zeros((len(observations), 0), dtype=np.float32)
        return flag_inputs(observations, self._layout, hold, self.chain_flags, self.leave_tests)


def slot_seeds(seed: int | None, num_envs: int, n_agents: int) -> list[int]:
    """The seed of each slot for the next reset: env j (slots j n .. j n + n - 1) gets `seed + j`; None draws a
    seed, as SB3's `VecEnv.seed`."""
    if seed is None:
        seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
    return [seed + i // n_agents for i in range(num_envs)]


def slot_actions(actions: np.ndarray, num_envs: int, action_shape: tuple[int, ...], slots: str) -> np.ndarray:
    """`actions` as an array of one action per slot; a wrong shape raises ValueError naming the expected one
    (`slots` says how the slots are made up, e.g. "8 copies x 10 robots")."""
    actions = np.asarray(actions)
    expected = (num_envs, *action_shape)
    if actions.shape != expected:
        raise ValueError(f"actions of shape {actions.shape}: expected {expected} (one action per slot: {slots})")
    return actions


def slot_info(info: dict, terminated: bool, truncated: bool, observation: np.ndarray) -> dict[str, Any]:
    """A slot's SB3 info after a step: a copy of the env's info with `TimeLimit.truncated` (a time-limit end, so PPO
    bootstraps) and, where the episode ended, `terminal_observation` (a copy) and `is_success`."""
    result = dict(info)
    result["TimeLimit.truncated"] = bool(truncated and not terminated)
    if terminated or truncated:
        result["terminal_observation"] = np.array(observation)
        result["is_success"] = bool(terminated)
    return result


def _is_wrapped(env: Any, wrapper_class: type) -> bool:
    while env is not None:
        if isinstance(env, wrapper_class):
            return True
        env = getattr(env, "env", None)
    return False
