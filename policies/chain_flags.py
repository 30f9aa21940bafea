"""Flags a behaviours-level model's input may end with: what the reference controller knows of a chain member that
the previous primitive alone does not say. Two groups: the chain flags (`ModelCard.chain_flags`),

- **finished**: the robot's HOLD began with the prey in reach (seen nearer than `PREY_FINISH_DISTANCE`), the
  controller's Finished state, which `Primitive.HOLD` shares with Chain. A memory, kept by `hold_memory` from the
  robot's own choices and observations.
- **tail**: the controller's tail test on the observation alone: the robot shows a chain colour, sees the colour
  before it (its previous neighbour) and no successor within `SUCCESSOR_DISTANCE`. Only a tail leaves a chain with
  P(c->e); a member with a successor never does (`ChainController._chain_transitions`).

and the leave tests (`ModelCard.leave_tests`), the controller's two other reasons for a member to leave, also read
from the observation alone:

- **previous lost**: the robot shows a chain colour and does not see the colour before it (Chain -> Search, and a
  finished robot's only way out);
- **folded**: it sees the previous neighbour and a successor within FOLDED of each other in bearing (a chain member
  folded back on its chain leaves for search; a finished robot does not).

The controller's clones spread their probability of leaving HOLD over members that the controller never lets go,
and most of it over finished robots (docs/learning.md); these flags give the network the distinction to learn.
`policies.learned_kernels` has the compiled twins (tests/test_learned_engine.py binds them).
"""

from __future__ import annotations

import numpy as np

from chainenv.layout import ObservationLayout, next_led
from policies import schemas
from policies.behaviour_wrapper import Primitive
from policies.controller import FOLDED, PREY_FINISH_DISTANCE, previous_led
from policies.perception import RED, Perception

CHAIN_FLAGS = 2  # input values: finished, tail
LEAVE_TESTS = 2  # input values: previous lost, folded
COS_FOLDED = float(np.cos(FOLDED))  # as the controller compares it
NOT_HOLDING, HOLDING, FINISHED_HOLD = 0, 1, 2  # `hold_memory`'s states


def prey_in_reach(obs: np.ndarray, layout: ObservationLayout) -> np.ndarray:
    """(n,) bool: the robot sees the prey nearer than PREY_FINISH_DISTANCE (the controller's Explore -> Finished)."""
    p = Perception.from_observations(obs, layout)
    return p.seen[:, RED] & (p.distance[:, RED] < PREY_FINISH_DISTANCE)


def hold_memory(state: np.ndarray, choices: np.ndarray, prey_near: np.ndarray) -> np.ndarray:
    """(n,) int8 memory after a decision: NOT_HOLDING unless the robot chose HOLD; a HOLD that begins is
    FINISHED_HOLD where the prey was in reach when it was chosen, else HOLDING; a HOLD that goes on keeps its state."""
    holding = np.asarray(choices) == Primitive.HOLD
    began = np.where(prey_near, FINISHED_HOLD, HOLDING)
    return np.where(holding, np.where(state > NOT_HOLDING, state, began), NOT_HOLDING).astype(np.int8)


def _member_tests(obs: np.ndarray, layout: ObservationLayout) -> tuple[np.ndarray, ...]:
    """(n,) each: the robot shows a chain colour, sees the colour before its own, has a successor, is folded (one
    perception for all four)."""
    own = layout.led_of(obs)
    lit = own > 0
    p = Perception.from_observations(obs, layout)
    follow = np.where(lit, previous_led(np.maximum(own, 1)), 1)
    seen = lit & p.sees(follow)
    successor = schemas.has_successor(p, follow)
    bend = np.sum(p.toward(follow) * p.toward(next_led(next_led(follow))), axis=1)
    return lit, seen, successor, seen & successor & (bend > COS_FOLDED)


def tail_test(obs: np.ndarray, layout: ObservationLayout) -> np.ndarray:
    """(n,) bool: the robot shows a chain colour, sees its previous neighbour's colour and no successor."""
    _, seen, successor, _ = _member_tests(obs, layout)
    return seen & ~successor


def leave_tests(obs: np.ndarray, layout: ObservationLayout) -> np.ndarray:
    """(n, LEAVE_TESTS) float32: previous lost, folded (the controller's tests with the colour before the robot's
    own)."""
    lit, seen, _, folded = _member_tests(obs, layout)
    return np.stack([lit & ~seen, folded], axis=1).astype(np.float32)


def flag_inputs(obs: np.ndarray, layout: ObservationLayout, state: np.ndarray, chain_flags: bool,
                with_tests: bool) -> np.ndarray:
    """(n, CHAIN_FLAGS and/or LEAVE_TESTS) float32, what a card with `chain_flags` and `leave_tests` appends to the
    input: finished (from the memory `state`) and tail, then previous lost and folded."""
    lit, seen, successor, folded = _member_tests(obs, layout)
    columns = [state == FINISHED_HOLD, seen & ~successor] if chain_flags else []
    if with_tests:
        columns += [lit & ~seen, folded]
    return np.stack(columns, axis=1).astype(np.float32)
