"""The compiled behaviour primitives (`policies.behaviour_kernels.execute`) are `BehaviourExecutor`'s: given the
same observations, choices and draws, the same actions and memory at every step of an episode."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import chainenv
from policies import behaviour_kernels, schemas
from policies.behaviour_wrapper import BehaviourExecutor, Primitive

MEMORY = ("follow", "previous", "turn_steps", "turn_sign")


@pytest.mark.parametrize("explore", ["orbit", "along"])
@pytest.mark.parametrize("fields, seed", [(dict(n_robots=10, prey_distance=0.6), 1),
                                          (dict(n_robots=8, prey_distance=None, ir_count=8, blobs_per_colour=2), 2)])
def test_the_compiled_primitives_act_as_the_numpy_executor(fields, seed, explore):
    env = chainenv.parallel_env(**fields)
    observations, _ = env.reset(seed=seed)
    n = env.config.n_robots
    reference = BehaviourExecutor(env.layout, explore=explore)
    reference.reset(n, seed)
    memory = {"follow": np.zeros(n, dtype=np.int64), "previous": np.full(n, -1, dtype=np.int64),
              "turn_steps": np.zeros(n, dtype=np.int64), "turn_sign": np.ones(n)}
    circle_sign = reference.circle_sign.copy()
    constants = behaviour_kernels.executor_constants(explore=explore)
    actions = np.zeros((n, 6), dtype=np.float32)
    choice_rng = np.random.default_rng(seed)
    seen = {"lit": 0, "orbit": 0, "turn": 0}
    for step in range(600):
        if step % 10 == 0:  # held choices, so that followed colours are tracked for a while
            choices = choice_rng.integers(0, len(Primitive), n)
        obs = np.stack([observations[a] for a in env.possible_agents])
        draws = copy.deepcopy(reference._rng)  # the executor's next draws, replayed
        starts, signs = (schemas.search_turn_draws(draws, n) if (choices == Primitive.SEARCH).any()
                         else (np.zeros(n, dtype=np.int64), np.zeros(n)))
        expected = reference(obs, choices)
        behaviour_kernels.execute(obs, choices, memory["follow"], memory["previous"], circle_sign,
                                  memory["turn_steps"], memory["turn_sign"], starts, signs, env.layout.front_ir,
                                  env.layout.ir_directions, constants, actions)
        np.testing.assert_array_equal(actions, expected, err_msg=f"step {step}")
        for name in MEMORY:
            np.testing.assert_array_equal(memory[name], getattr(reference, name), err_msg=f"{name}, step {step}")
        tracked = (memory["follow"] != 0) & (choices != Primitive.SEARCH)
        seen["lit"] += int((expected[:, 3:] > 0).any(axis=1).sum())
        seen["orbit"] += int((tracked & np.isin(choices, [Primitive.OUTWARD, Primitive.HOMEWARD])).sum())
        seen["turn"] += int((memory["turn_steps"] > 0).sum())
        observations, *_ = env.step(dict(zip(env.possible_agents, expected)))
    assert min(seen.values()) > 0, seen  # chain holding, orbits and search turns all happened
