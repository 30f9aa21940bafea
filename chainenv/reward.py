"""The team reward, the same for every robot (docs/model.md explains the shape).

sparse: `success_bonus` at the step the trial succeeds, plus `path_step_reward` per step while a path exists.
shaped: sparse + `shaping_scale` * (gamma * phi(s') - phi(s)), a potential-based term (Ng et al. 1999) that leaves
the optimal policies unchanged; phi is how far the nest-rooted chains reach towards the prey, in [0, 1], and it is 0
at termination as the theorem requires.
"""

from __future__ import annotations

import numpy as np

from chainenv.config import ChainEnvConfig
from chainenv.path import ChainAnalysis
from chainenv.world import WorldState


def reach_potential(state: WorldState, analysis: ChainAnalysis) -> float:
    """1 - (distance from the prey to the nest or the nearest chain member) / D, clipped to [0, 1]."""
    if state.prey is None:
        return 0.0
    points = np.vstack([state.nest[None, :], state.positions[analysis.depths > 0]])
    nearest = np.min(np.hypot(*(points - state.prey).T))
    return float(np.clip(1.0 - nearest / state.config.prey_distance, 0.0, 1.0))


class TeamReward:
    """Computes the per-step team reward for one episode; `reset` at the start of each episode."""

    def __init__(self, config: ChainEnvConfig) -> None:
        self.config = config
        self._potential = 0.0

    def reset(self, state: WorldState, analysis: ChainAnalysis) -> None:
        self._potential = reach_potential(state, analysis)

    def __call__(self, state: WorldState, analysis: ChainAnalysis, succeeded: bool) -> float:
        c = self.config
        reward = c.path_step_reward * analysis.has_path + c.success_bonus * succeeded
        if c.reward == "shaped":
            potential = 0.0 if succeeded else reach_potential(state, analysis)
            reward += c.shaping_scale * (c.shaping_gamma * potential - self._potential)
            self._potential = potential
        return float(reward)
