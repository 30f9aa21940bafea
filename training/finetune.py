"""PPO fine-tuning of a cloned controller that does not forget it: a behaviour-cloning term towards the frozen
clone, decaying to 0, and a critic warm-up (issue 13).

    python -m training.train_ppo --resume models/clone_along_behaviours_10x1.8.zip --action-level behaviours \\
        --previous-primitive --schema-params controller --explore along --engine compiled \\
        --bc-coef 1.0 --bc-decay-steps 10000000 --critic-warmup-steps 2000000 ...

`RegularisedPPO` is SB3's PPO with two additions, both keyed by the model's step count (agent-decisions):

- **Behaviour-cloning term.** After each PPO update, one pass over the rollout's observations (minibatches of
  `batch_size`, the policy's own optimiser) minimising `w(t) x KL(clone || policy)`, the clone frozen, with
  `w(t) = bc_coef x (1 - (t - warm-up) / bc_decay_steps)`, clipped at 0 (`bc_decay_steps` 0: constant). The
  forward KL (the clone's probabilities as the target) is mass-covering: it keeps the policy's small probabilities
  where the clone has them, and the clone is run sampling, where those are the controller's P(e->c) and P(c->e).
  SB3's `PPO.train` is one method with no hook for an extra loss term; a separate pass after it keeps it whole
  (copying its 100 lines to add one term would fork SB3), at the price of alternating the two objectives instead
  of summing them in each minibatch. At `bc_coef` 0 no pass runs and the update is PPO's, bit for bit.
- **Critic warm-up.** The clone's value head was never trained (`training.imitation` fits the actor only). For
  its first `critic_warmup_steps` the actor is frozen (no gradient reaches it; SB3's Adam skips parameters without
  one), so the updates fit the critic to the clone's own returns before advantages from it move the actor; a
  random critic's advantages would otherwise push the clone off at the start, before the BC term could help.

With a clone, the KL to it on each rollout's observations is logged as `train/kl_to_clone` and the weight as
`train/bc_coef`; with a warm-up, `train/actor_frozen`. Saved models are plain PPO zips (the clone and the schedule
are not saved with them).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.policies import ActorCriticPolicy

KL_CHUNK = 8192  # rows per forward pass when measuring the KL over a whole rollout


@dataclass(frozen=True)
class FineTuneSchedule:
    """The behaviour-cloning weight and the critic warm-up, in agent-decisions of the model's step count."""

    bc_coef: float = 0.0
    bc_decay_steps: int = 0  # after the warm-up, the weight falls linearly to 0 over these; 0 = it stays bc_coef
    critic_warmup_steps: int = 0  # the actor is frozen until the model has this many steps

    def __post_init__(self) -> None:
        if not (isinstance(self.bc_coef, (int, float)) and 0.0 <= self.bc_coef < float("inf")):
            raise ValueError(f"bc_coef = {self.bc_coef!r} must be a finite number >= 0")
        for name in ("bc_decay_steps", "critic_warmup_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} = {value!r} must be an int >= 0")

    def actor_frozen(self, steps: int) -> bool:
        return steps <= self.critic_warmup_steps

    def bc_weight(self, steps: int) -> float:
        """The behaviour-cloning weight at `steps`; 0 during the warm-up (the actor does not move then)."""
        if self.actor_frozen(steps) or self.bc_coef == 0.0:
            return 0.0
        if self.bc_decay_steps == 0:
            return float(self.bc_coef)
        return float(self.bc_coef) * max(0.0, 1.0 - (steps - self.critic_warmup_steps) / self.bc_decay_steps)


def frozen_clone(model: PPO) -> ActorCriticPolicy:
    """`model`'s policy as the fixed target of the BC term: evaluation mode, no gradients."""
    clone = model.policy
    clone.set_training_mode(False)
    for parameter in clone.parameters():
        parameter.requires_grad_(False)
    return clone


def kl_to_clone(policy: ActorCriticPolicy, clone: ActorCriticPolicy, observations: torch.Tensor) -> torch.Tensor:
    """Mean over `observations` of KL(clone || policy), differentiable in the policy."""
    with torch.no_grad():
        target = clone.get_distribution(observations).distribution
    return torch.distributions.kl_divergence(target, policy.get_distribution(observations).distribution).mean()


@contextmanager
def _actor_frozen(policy: ActorCriticPolicy, frozen: bool) -> Iterator[None]:
    """Within it, with `frozen`, no gradient reaches the actor (its hidden layers and action head)."""
    actor = [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters()]
    for parameter in actor:
        parameter.requires_grad_(not frozen)
    try:
        yield
    finally:
        for parameter in actor:
            parameter.requires_grad_(True)


class RegularisedPPO(PPO):
    """PPO with a decaying behaviour-cloning term towards a frozen clone and a critic warm-up (module docstring).
    Build or load it as PPO, then call `regularise`; until then it trains as PPO."""

    clone: ActorCriticPolicy | None = None
    schedule: FineTuneSchedule = FineTuneSchedule()

    def regularise(self, clone: ActorCriticPolicy | None, schedule: FineTuneSchedule) -> RegularisedPPO:
        """Set the BC target (None: no BC term, nor its KL logged) and the schedule; returns self."""
        if schedule.bc_coef > 0 and clone is None:
            raise ValueError(f"bc_coef = {schedule.bc_coef}: the behaviour-cloning term needs a clone")
        self.clone = clone
        self.schedule = schedule
        return self

    def train(self) -> None:
        frozen = self.schedule.actor_frozen(self.num_timesteps)
        with _actor_frozen(self.policy, frozen):
            super().train()
        if self.schedule.critic_warmup_steps:
            self.logger.record("train/actor_frozen", float(frozen))
        if self.clone is None:
            return
        weight = self.schedule.bc_weight(self.num_timesteps)
        if weight > 0:
            self._bc_pass(weight)
        self.logger.record("train/bc_coef", weight)
        self.logger.record("train/kl_to_clone", self.rollout_kl())

    def _bc_pass(self, weight: float) -> None:
        """One pass over the rollout's observations minimising weight x KL(clone || policy)."""
        self.policy.set_training_mode(True)
        for batch in self.rollout_buffer.get(self.batch_size):
            loss = weight * kl_to_clone(self.policy, self.clone, batch.observations)
            self.policy.optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
        self.policy.set_training_mode(False)

    def rollout_kl(self) -> float:
        """Mean KL(clone || policy) over the last rollout's observations (no draws: the update stays reproducible)."""
        observations = self.rollout_buffer.observations.reshape(-1, *self.observation_space.shape)
        total = 0.0
        with torch.no_grad():
            for start in range(0, len(observations), KL_CHUNK):
                chunk = torch.as_tensor(observations[start:start + KL_CHUNK], device=self.device)
                total += kl_to_clone(self.policy, self.clone, chunk).item() * len(chunk)
        return total / len(observations)

    def _excluded_save_params(self) -> list[str]:
        """Saved models are plain PPO: without the clone and the schedule."""
        return [*super()._excluded_save_params(), "clone", "schedule"]


def load_clone(path: Any) -> ActorCriticPolicy:
    """The BC target: the policy of the model zip at `path`, frozen."""
    return frozen_clone(PPO.load(path, device="cpu"))
