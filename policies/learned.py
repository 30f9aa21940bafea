"""A saved SB3 model as a policy with the controller's protocol: `reset(agents, seed)`, `act(observations)`.

Models made by `training.train_ppo` carry a `ModelCard` inside their zip (the attribute `chainenv_card`, which SB3
saves and restores with the model): the observation layout and the action level they were trained for. Loading
checks the card against the model's spaces and, when given, the env's layout, and refuses a mismatch by name.
Needs the `train` extra (stable-baselines3).
"""

from __future__ import annotations

import dataclasses
import hashlib

import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.spaces import Box

from chainenv.layout import ACTION_LAYOUT, ObservationLayout
from policies.behaviour_wrapper import EXPLORE_MOTIONS, PRIMITIVE_PARAMS, BehaviourExecutor, Primitive
from policies.chain_flags import CHAIN_FLAGS, LEAVE_TESTS, NOT_HOLDING, flag_inputs, hold_memory, prey_in_reach
from policies.params import DEFAULT_PARAMS

ACTION_LEVELS = ("wheels", "behaviours")
SAMPLING_SEED_STREAM = 0x5A3D  # separates a stochastic behaviours policy's draws from the executor's
SCHEMA_PARAMS = {"primitives": PRIMITIVE_PARAMS, "controller": DEFAULT_PARAMS}
"""The schema parameters a behaviours model's primitives run with: those the PPO models were trained with
(tail_prey_pull 0.5), or the reference controller's own (1.0), which its clones (`training.imitation`) use."""
CARD_ATTRIBUTE = "chainenv_card"


@dataclass(frozen=True)
class ModelCard:
    """What a learned model was made for; stored in its zip."""

    action_level: str  # 'wheels' (the env's Box(6)) or 'behaviours' (Discrete(5) primitives)
    ir_count: int
    blobs_per_colour: int
    decision_steps: int = 1  # behaviours: control steps per decision (`BehaviourActions(decision_steps=)`)
    frame_stack: int = 1  # the model sees its last frame_stack decisions' observations (SB3 `VecFrameStack`)
    previous_primitive: bool = False  # behaviours: the input ends with a one-hot of the robot's previous primitive
    schema_params: str = "primitives"  # behaviours: the primitives' parameters, a key of SCHEMA_PARAMS
    explore: str = "orbit"  # behaviours: how OUTWARD and HOMEWARD move, one of EXPLORE_MOTIONS
    chain_flags: bool = False  # behaviours: the input ends with the finished and tail flags (`policies.chain_flags`)
    leave_tests: bool = False  # behaviours: then with the previous-lost and folded tests (`policies.chain_flags`)

    def __post_init__(self) -> None:
        if self.action_level not in ACTION_LEVELS:
            raise ValueError(f"action_level {self.action_level!r} is not one of {ACTION_LEVELS}")
        if self.schema_params not in SCHEMA_PARAMS:
            raise ValueError(f"schema_params {self.schema_params!r} is not one of {tuple(SCHEMA_PARAMS)}")
        if self.explore not in EXPLORE_MOTIONS:
            raise ValueError(f"model card explore {self.explore!r} is not one of {EXPLORE_MOTIONS}")
        for name in ("previous_primitive", "chain_flags", "leave_tests"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"model card {name} = {getattr(self, name)!r} must be a bool")
        for name in ("ir_count", "blobs_per_colour", "decision_steps", "frame_stack"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"model card {name} = {value!r} must be a positive int")
        if self.action_level == "wheels" and (self.decision_steps != 1 or self.previous_primitive):
            raise ValueError(f"decision_steps = {self.decision_steps!r}, previous_primitive = "
                             f"{self.previous_primitive!r}: only the behaviours level decides less often than every "
                             "control step or reads its previous primitive")
        for name in ("chain_flags", "leave_tests"):
            if getattr(self, name) and (self.action_level != "behaviours" or self.frame_stack != 1):
                raise ValueError(f"{name} with action_level {self.action_level!r} and frame_stack "
                                 f"{self.frame_stack}: the chain flags and leave tests are for behaviours-level "
                                 "models without a frame stack")

    @property
    def input_size(self) -> int:
        """Length of the model's input: the stacked observations, the previous primitive's one-hot, the chain
        flags, the leave tests."""
        return (self.layout.size * self.frame_stack + (len(Primitive) if self.previous_primitive else 0)
                + (CHAIN_FLAGS if self.chain_flags else 0) + (LEAVE_TESTS if self.leave_tests else 0))

    @property
    def layout(self) -> ObservationLayout:
        return ObservationLayout(ir_count=self.ir_count, blobs_per_colour=self.blobs_per_colour)

    @classmethod
    def for_layout(cls, layout: ObservationLayout, action_level: str, decision_steps: int = 1,
                   frame_stack: int = 1, previous_primitive: bool = False,
                   schema_params: str = "primitives", explore: str = "orbit",
                   chain_flags: bool = False, leave_tests: bool = False) -> ModelCard:
        return cls(action_level=action_level, ir_count=layout.ir_count, blobs_per_colour=layout.blobs_per_colour,
                   decision_steps=decision_steps, frame_stack=frame_stack, previous_primitive=previous_primitive,
                   schema_params=schema_params, explore=explore, chain_flags=chain_flags, leave_tests=leave_tests)


def previous_one_hot(previous: np.ndarray) -> np.ndarray:
    """(n, len(Primitive)) float32 one-hot of each robot's previous primitive; a row of zeros where it is -1 (before
    the episode's first decision)."""
    previous = np.asarray(previous, dtype=np.int64)
    one_hot = np.zeros((len(previous), len(Primitive)), dtype=np.float32)
    chose = previous >= 0
    one_hot[np.flatnonzero(chose), previous[chose]] = 1.0
    return one_hot


def attach_card(model: Any, card: ModelCard) -> None:
    """Make every later `model.save` (final model and checkpoints) carry `card`."""
    setattr(model, CARD_ATTRIBUTE, asdict(card))


class LearnedPolicy:
    """A shared-parameter SB3 policy applied to every robot; deterministic actions unless told otherwise."""

    def __init__(self, model: Any, card: ModelCard, deterministic: bool = True, min_probability: float = 0.0) -> None:
        if not isinstance(min_probability, (int, float)) or not 0.0 <= min_probability < 1.0:
            raise ValueError(f"min_probability = {min_probability!r} must be a number in [0, 1)")
        _check_spaces(model, card)
        self.model = model
        self.card = card
        self.deterministic = deterministic
        self.min_probability = float(min_probability)  # sampling: primitives less likely than this are never drawn
        self._executor = (BehaviourExecutor(card.layout, SCHEMA_PARAMS[card.schema_params], card.explore)
                          if card.action_level == "behaviours" else None)
        self.agents: list[str] = []
        self._steps = 0  # control steps since reset: a behaviours model decides every card.decision_steps
        self._choices: np.ndarray | None = None
        self._hold_state = np.zeros(0, dtype=np.int8)  # chain flags: `policies.chain_flags.hold_memory` per robot
        self._stacked: Any = None  # SB3 StackedObservations: the last frame_stack decisions' observations
        self._rng = np.random.default_rng()  # a stochastic behaviours policy's draws (seeded by `reset`)

    @classmethod
    def load(cls, path: str | Path, layout: ObservationLayout | None = None,
             deterministic: bool = True, min_probability: float = 0.0) -> LearnedPolicy:
        """Load a PPO zip; with `layout` (e.g. `env.layout`), refuse a model made for another layout."""
        from stable_baselines3 import PPO

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no model file {path}")
        try:
            model = PPO.load(path, device="cpu")
        except (zipfile.BadZipFile, EOFError, KeyError, ValueError, RuntimeError, AssertionError) as error:
            raise ValueError(f"{path} is not a readable SB3 model zip (truncated or corrupt?): {error}") from error
        card = read_card(model, path)
        if layout is not None and layout != card.layout:
            raise ValueError(f"{path} was trained for observation layout {_describe(card.layout)}, "
                             f"the env's layout is {_describe(layout)}")
        return cls(model, card, deterministic, min_probability)

    @property
    def choices(self) -> np.ndarray | None:
        """(n,) the primitives (behaviours level) or (n, 6) actions of the latest decision; None before the first."""
        return self._choices

    @property
    def followed(self) -> np.ndarray:
        """(n,) the LED colour each robot's primitives follow now (0 = none yet); behaviours level only."""
        if self._executor is None:
            raise ValueError("followed: a wheels-level model follows no colour")
        return self._executor.follow.copy()

    @property
    def hold_state(self) -> np.ndarray:
        """(n,) each robot's `policies.chain_flags.hold_memory` state (finished or not while it holds); kept for a
        model whose card has `chain_flags`, else NOT_HOLDING throughout."""
        return self._hold_state.copy()

    def reset(self, agents: list[str], seed: int | None = None) -> None:
        """Start an episode for `agents`; `seed` fixes the behaviour primitives' random turns and, when the policy
        is stochastic, its sampled primitives."""
        self.agents = list(agents)
        self._steps = 0
        self._choices = None
        self._hold_state = np.full(len(agents), NOT_HOLDING, dtype=np.int8)
        if self._executor is not None:
            self._executor.reset(len(agents), seed)
            if seed is not None:
                self._rng = np.random.default_rng([seed, SAMPLING_SEED_STREAM])

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        if not self.agents:
            raise RuntimeError("call reset(agents, seed) before act()")
        obs = np.stack([observations[a] for a in self.agents])
        if obs.shape[1] != self.card.layout.size:
            raise ValueError(f"observations have {obs.shape[1]} values, the model was trained for layout "
                             f"{_describe(self.card.layout)}")
        if self._steps % self.card.decision_steps == 0:
            self._choices = self._decide(self._model_input(obs))
            if self.card.chain_flags:  # the flags' memory, kept only for a model that reads it
                self._hold_state = hold_memory(self._hold_state, self._choices, prey_in_reach(obs, self.card.layout))
        actions = self._choices if self._executor is None else self._executor(obs, self._choices)
        self._steps += 1
        return {agent: np.asarray(actions[i], dtype=np.float32) for i, agent in enumerate(self.agents)}

    def _decide(self, inputs: np.ndarray) -> np.ndarray:
        """The model's actions; a stochastic behaviours policy samples its primitives from the model's probabilities
        with its own seeded generator (SB3 would draw from torch's global one, which no trial seed fixes)."""
        if self.deterministic or self._executor is None:
            return self.model.predict(inputs, deterministic=self.deterministic)[0]
        import torch

        with torch.no_grad():
            distribution = self.model.policy.get_distribution(torch.as_tensor(inputs, dtype=torch.float32))
            probs = distribution.distribution.probs.numpy()
        rare = (probs < self.min_probability) & (probs < probs.max(axis=1, keepdims=True))  # keep the likeliest
        probs = np.where(rare, 0.0, probs)
        draws = self._rng.random((len(probs), 1)) * probs.sum(axis=1, keepdims=True)
        return np.minimum((np.cumsum(probs, axis=1) <= draws).sum(axis=1), len(Primitive) - 1)

    def _model_input(self, obs: np.ndarray) -> np.ndarray:
        """The model's input as in training: the observations, stacked when the card says so, then the previous
        primitive's one-hot (`previous_one_hot`; zeros before the episode's first decision), the chain flags and
        the leave tests (`policies.chain_flags`) when it says so."""
        parts = [self._stack(obs)]
        if self.card.previous_primitive:
            parts.append(previous_one_hot(np.full(len(obs), -1) if self._steps == 0 else self._choices))
        if self.card.chain_flags or self.card.leave_tests:
            parts.append(flag_inputs(obs, self.card.layout, self._hold_state, self.card.chain_flags,
                                     self.card.leave_tests))
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)

    def _stack(self, obs: np.ndarray) -> np.ndarray:
        """The observations stacked like SB3's `VecFrameStack` (zeros before the episode's first decision) when the
        card says so."""
        if self.card.frame_stack == 1:
            return obs
        from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

        if self._steps == 0:
            space = Box(-np.inf, np.inf, obs.shape[1:], dtype=np.float32)
            self._stacked = StackedObservations(len(obs), self.card.frame_stack, space)
            return self._stacked.reset(obs)
        return self._stacked.update(obs, np.zeros(len(obs), dtype=bool), [{} for _ in obs])[0]


def from_file(seed: int | None = None, path: str = "", digest: str = "", deterministic: bool = True,
              min_probability: float = 0.0, torch_threads: int = 1) -> LearnedPolicy:
    """Factory for `evaluation` specs (`policies.learned.from_file:path=models/x.zip,digest=sha256-1a2b3c4d5e6f`);
    the trial's policy seed reaches the policy through `reset` (and fixes a stochastic policy's sampled primitives:
    `deterministic=0` samples, as the clones of the controller are evaluated; `min_probability` then drops the
    primitives less likely than it, so that the small leftover probabilities of a confident clone do not break a
    chain now and then).

    `digest`, 'sha256-' and a prefix (12 hex digits or more) of the file's SHA-256 (`file_digest`), pins the model:
    a results DB keys trials by the spec, so without it a retrained file at the same path would reuse the old
    model's trials; with it the spec changes with the file, and a file that no longer matches is refused.

    Sets torch's CPU threads for the process: sweep workers run side by side, one per core, and torch's default of
    one thread per core in each would oversubscribe the cores."""
    import torch

    if digest:
        actual = file_digest(path)
        if not (isinstance(digest, str) and digest.startswith("sha256-") and len(digest) >= 19
                and actual.startswith(digest.lower())):
            raise ValueError(f"{path} has digest {actual[:19]}..., the spec's digest is {digest!r} ('sha256-' and at "
                             "least 12 hex digits of it): the file changed, or the digest is wrong")
    if deterministic not in (True, False):  # a spec's 'deterministic=0' arrives as the int 0
        raise ValueError(f"deterministic = {deterministic!r} must be true or false (1 or 0 in a spec)")
    torch.set_num_threads(torch_threads)
    return LearnedPolicy.load(path, deterministic=bool(deterministic), min_probability=min_probability)


def file_digest(path: str | Path) -> str:
    """'sha256-' and the SHA-256 of a model file in hex (the first 19 characters are enough for `from_file`)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no model file {path}")
    return "sha256-" + hashlib.sha256(path.read_bytes()).hexdigest()


def read_card(model: Any, source: str | Path) -> ModelCard:
    """The card a loaded model carries, checked against its spaces; refuses a model without one."""
    raw = getattr(model, CARD_ATTRIBUTE, None)
    if not isinstance(raw, dict):
        raise ValueError(f"{source} has no chainenv model card; before saving a model made outside "
                         "training.train_ppo, call policies.learned.attach_card(model, ModelCard(...))")
    names = {f.name for f in dataclasses.fields(ModelCard)}
    required = {f.name for f in dataclasses.fields(ModelCard) if f.default is dataclasses.MISSING}
    if not required <= set(raw) <= names:  # a card from before an optional field existed has its default
        raise ValueError(f"{source}: its model card has fields {sorted(raw)}, expected {sorted(required)} and "
                         f"optionally {sorted(names - required)}")
    card = ModelCard(**raw)
    _check_spaces(model, card)
    return card


def _check_spaces(model: Any, card: ModelCard) -> None:
    """Refuse a model whose spaces disagree with its card."""
    shape = tuple(model.observation_space.shape)
    if shape != (card.input_size,):
        raise ValueError(f"the model's observation space has shape {shape}, its card says layout "
                         f"{_describe(card.layout)} x frame_stack {card.frame_stack}"
                         f"{' + the previous primitive' if card.previous_primitive else ''}"
                         f"{' + the chain flags' if card.chain_flags else ''}"
                         f"{' + the leave tests' if card.leave_tests else ''}")
    action = model.action_space
    expected = (len(Primitive),) if card.action_level == "behaviours" else (ACTION_LAYOUT.size,)
    size = (int(action.n),) if hasattr(action, "n") else tuple(action.shape)
    if size != expected:
        raise ValueError(f"the model's action space {action} does not fit action level {card.action_level!r}")


def _describe(layout: ObservationLayout) -> str:
    return f"(ir_count={layout.ir_count}, blobs_per_colour={layout.blobs_per_colour}: {layout.size} values)"
