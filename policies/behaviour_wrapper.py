"""Behaviour-level actions for learning: each robot picks one of the reference controller's primitives per step.

`BehaviourActions(env)` is a ParallelEnv whose per-robot action is `Discrete(5)` (`Primitive`); `BehaviourExecutor`
turns the choices into the env's wheel + LED actions with the controller's motor schemas (`policies.schemas`) and
constants, and keeps the memory the primitives need (the colour each robot follows, its turn timer). The policy
decides when to join and leave chains -- what the controller does with its two fixed probabilities.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any

import numpy as np
from gymnasium.spaces import Discrete
from pettingzoo import ParallelEnv
from pettingzoo.utils import BaseParallelWrapper

from chainenv.layout import Led, ObservationLayout, make_actions, next_led
from policies import schemas
from policies.controller import REACHED, previous_led
from policies.params import ControllerParams, controller_params
from policies.perception import RED, Perception

PRIMITIVE_PARAMS = controller_params(tail_prey_pull=0.5)
"""The schemas' distances and gains inside the primitives: those the shipped behaviour-level models were trained with
(issue 5), kept when the reference controller's were calibrated (issue 11), so that the models act as trained."""
EXECUTOR_SEED_STREAM = 0xBE4A  # separates the executor's draws from the env's when both come from one seed
EXPLORE_MOTIONS = ("orbit", "along")
"""How OUTWARD and HOMEWARD pass along a chain: 'orbit' each followed member the robot's own way and go on to any
blob of the next colour (the controller's explore until issue 11; the shipped models were trained with it), or
'along', the controller's explore since then (`schemas.pass_along`: round each member to its far side from the
neighbour the robot came from, on only to a neighbour of that member)."""


def check_explore(explore: str) -> None:
    """Refuse, naming it, an explore motion that is not one of `EXPLORE_MOTIONS`."""
    if explore not in EXPLORE_MOTIONS:
        raise ValueError(f"explore {explore!r} is not one of {EXPLORE_MOTIONS}")


class Primitive(IntEnum):
    """The behaviour-level action of one robot."""

    SEARCH = 0  # random walk: straight ahead, turn on the spot for a random while at an obstacle in front
    OUTWARD = 1  # pass along the chain towards its tail, following the next colour once the followed one is reached
    HOMEWARD = 2  # the same towards the nest, following the previous colour
    HOLD = 3  # be a chain member: keep chain spacing to the followed colour, align, show the colour after it
    APPROACH_PREY = 4  # head for the prey in view (straight ahead when none is)


class BehaviourExecutor:
    """Primitives -> env actions for n robots at once, with the per-robot memory they need.

    `params` are the schemas' distances and gains: `PRIMITIVE_PARAMS` (what the PPO models were trained with), or
    the reference controller's own (`policies.params.DEFAULT_PARAMS`) for a clone of the controller; `explore` is
    one of `EXPLORE_MOTIONS` ('along' for a clone of today's controller)."""

    def __init__(self, layout: ObservationLayout, params: ControllerParams = PRIMITIVE_PARAMS,
                 explore: str = "orbit") -> None:
        check_explore(explore)
        self.layout = layout
        self.params = params
        self.explore = explore
        self._ir_directions = layout.ir_directions  # (ir_count, 2)
        self._front_ir = layout.front_ir
        self._rng = np.random.default_rng()
        self.reset(0)

    def reset(self, n: int, seed: int | None = None) -> None:
        """Forget all memory; `seed` fixes the random draws, None continues the current random stream."""
        if seed is not None:
            self._rng = np.random.default_rng([seed, EXECUTOR_SEED_STREAM])
        self.follow = np.zeros(n, dtype=np.int64)  # (n,) LED followed (OUTWARD, HOMEWARD) or held behind (HOLD)
        self.previous = np.full(n, -1, dtype=np.int64)  # (n,) last primitive, -1 before the first step
        self.circle_sign = self._rng.choice([-1.0, 1.0], size=n)  # (n,) way a robot passes round members
        self.turn_steps = np.zeros(n, dtype=np.int64)  # (n,) control steps of on-the-spot turning left
        self.turn_sign = np.ones(n)  # (n,)

    def __call__(self, obs: np.ndarray, choices: np.ndarray) -> np.ndarray:
        """Observations (n, size) and primitives (n,) -> actions (n, 6)."""
        choices = np.asarray(choices, dtype=np.int64).reshape(-1)
        if len(choices) != len(self.follow) or not np.isin(choices, list(Primitive)).all():
            raise ValueError(f"expected {len(self.follow)} primitives in 0..{len(Primitive) - 1}, got {choices}")
        p = Perception.from_observations(obs, self.layout)
        tracked = self._update_follow(p, choices)
        outward = self._pass(p, previous_led(self.follow))
        homeward = self._pass(p, next_led(self.follow)) if self.explore == "along" else outward  # one orbit serves
        straight = schemas.go_straight(p.n)
        motions = {
            Primitive.SEARCH: lambda: schemas.search_walk(p, choices == Primitive.SEARCH, self._front_ir,
                                                          self.turn_steps, self.turn_sign, self._rng),
            Primitive.OUTWARD: lambda: np.where(tracked[:, None], outward, straight),
            Primitive.HOMEWARD: lambda: np.where(tracked[:, None], homeward, straight),
            Primitive.HOLD: lambda: np.where(tracked[:, None], schemas.hold_chain(p, self.follow, self.params),
                                             0.0),
            Primitive.APPROACH_PREY: lambda: np.where(p.seen[:, RED, None],
                                                      schemas.approach(p.direction[:, RED]), straight),
        }
        vectors = np.zeros((p.n, 2))
        for primitive, motion in motions.items():
            mask = choices == primitive
            if mask.any():
                vectors[mask] = motion()[mask]
        vectors += schemas.collision_avoidance(p, self._ir_directions)
        leds = np.where((choices == Primitive.HOLD) & tracked, next_led(self.follow), Led.OFF)
        self.previous = choices
        return make_actions(schemas.to_wheels(vectors), leds)

    def _pass(self, p: Perception, came_from: np.ndarray) -> np.ndarray:
        """(n, 2) the motion past the followed member, coming from a neighbour of colour `came_from`."""
        if self.explore == "along":
            return schemas.pass_along(p, self.follow, came_from, self.circle_sign, self.params.orbit_radius)
        return schemas.circle_around(p.toward(self.follow), p.distance_to(self.follow), self.circle_sign,
                                     self.params.orbit_radius)

    def _update_follow(self, p: Perception, choices: np.ndarray) -> np.ndarray:
        """Take the nearest chain colour when HOLD starts or the followed colour is lost; OUTWARD and HOMEWARD go
        on to the next (previous) colour once the followed member is reached. Returns (n,) the followed colour is
        in view."""
        lost = (self.follow == Led.OFF) | ~p.sees(self.follow)  # LED 0 is no colour (camera colour 0 is red)
        pick = lost | ((choices == Primitive.HOLD) & (self.previous != Primitive.HOLD))
        self.follow[pick] = p.nearest_chain_led[pick]
        tracked = (self.follow != Led.OFF) & p.sees(self.follow)
        reached = tracked & (p.distance_to(self.follow) < REACHED)
        for primitive, step in ((Primitive.OUTWARD, next_led), (Primitive.HOMEWARD, previous_led)):
            onward = step(self.follow)
            linked = (p.linked(self.follow, onward, schemas.SUCCESSOR_DISTANCE) if self.explore == "along"
                      else p.sees(onward))
            go_on = (choices == primitive) & reached & linked
            self.follow[go_on] = onward[go_on]
        return (self.follow != Led.OFF) & p.sees(self.follow)


class BehaviourActions(BaseParallelWrapper):
    """A chainenv ParallelEnv whose per-robot action is a `Primitive` (Discrete(5)); observations are unchanged.

    With `decision_steps` = k > 1, one `step` runs the chosen primitives for k control steps (fewer if the episode
    ends first) and returns the last observations and the summed rewards: the policy decides once per k steps,
    which shortens the horizon it has to assign credit over by k.
    """

    def __init__(self, env: ParallelEnv, decision_steps: int = 1) -> None:
        super().__init__(env)
        if not isinstance(decision_steps, int) or isinstance(decision_steps, bool) or decision_steps < 1:
            raise ValueError(f"decision_steps = {decision_steps!r} must be a positive int")
        self.decision_steps = decision_steps
        self.executor = BehaviourExecutor(env.layout)
        self._action_space = Discrete(len(Primitive))
        self.action_spaces = dict.fromkeys(env.possible_agents, self._action_space)  # not the wrapped env's
        self._observations: dict[str, np.ndarray] | None = None

    def action_space(self, agent: str) -> Discrete:
        self.env.action_space(agent)  # refuses unknown agents
        return self._action_space

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        observations, infos = self.env.reset(seed=seed, options=options)
        self.executor.reset(len(self.env.possible_agents), seed)
        self._observations = observations
        return observations, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if self._observations is None:
            raise RuntimeError("call reset() before step()")
        agents = self.env.possible_agents
        missing = [a for a in agents if a not in actions]
        if missing:
            raise ValueError(f"no action for agent(s) {missing}; every robot acts every step")
        choices = np.array([int(actions[a]) for a in agents])
        total = dict.fromkeys(agents, 0.0)
        for _ in range(self.decision_steps):
            obs = np.stack([self._observations[a] for a in agents])
            env_actions = self.executor(obs, choices)
            observations, rewards, terminations, truncations, infos = self.env.step(dict(zip(agents, env_actions)))
            self._observations = observations
            for a in agents:
                total[a] += rewards[a]
            if not self.env.agents:
                break
        return observations, total, terminations, truncations, infos
