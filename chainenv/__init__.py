"""chainenv: self-organised path formation by robot chains (Nouyan & Dorigo 2006) as a PettingZoo environment.

    env = chainenv.parallel_env(n_robots=10, prey_distance=1.8)   # ParallelEnv
    aec = chainenv.env(n_robots=10)                               # the AEC form

`help(chainenv.ChainEnv)` gives the env's spec: observation, action, reward, termination, infos, state.
"""

from __future__ import annotations

from typing import Any

from pettingzoo import AECEnv
from pettingzoo.utils.conversions import parallel_to_aec

from chainenv.config import ChainEnvConfig, make_config
from chainenv.env import NO_ROBOT, NOT_YET, ChainEnv, path_of, reached
from chainenv.layout import (ACTION_LAYOUT, CAMERA_COLOURS, Led, ObservationLayout, StateLayout, make_action,
                             make_actions)
from chainenv.path import ChainAnalysis, analyse_chains, find_path
from chainenv.scene import Scene
from chainenv.world import WorldState, make_state

__version__ = "0.1.0"

raw_env = ChainEnv
"""The unwrapped ParallelEnv class."""


def parallel_env(config: ChainEnvConfig | None = None, render_mode: str | None = None, **fields: Any) -> ChainEnv:
    """The environment as a PettingZoo ParallelEnv; fields override `config` (or the defaults)."""
    return ChainEnv(config=config, render_mode=render_mode, **fields)


def env(config: ChainEnvConfig | None = None, render_mode: str | None = None, **fields: Any) -> AECEnv:
    """The environment as a PettingZoo AECEnv (robots act in turn; physics steps once all have acted)."""
    return parallel_to_aec(parallel_env(config=config, render_mode=render_mode, **fields))


__all__ = ["ACTION_LAYOUT", "CAMERA_COLOURS", "NOT_YET", "NO_ROBOT", "ChainAnalysis", "ChainEnv", "ChainEnvConfig",
           "Led", "ObservationLayout", "Scene", "StateLayout", "WorldState", "analyse_chains", "env", "find_path",
           "make_action", "make_actions", "make_config", "make_state", "parallel_env", "path_of", "raw_env",
           "reached"]
