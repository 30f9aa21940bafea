"""The controller's numba kernels give the same actions and memory as its numpy reference (`use_kernels=False`).

Two checks: whole episodes driven side by side (every step's float32 actions and every memory array equal), and
single steps on random observation stacks and random controller memory (hypothesis), with blob distances drawn on
the controller's thresholds so that every comparison's boundary is hit.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import chainenv
from chainenv.layout import BLOB_FIELDS, CAMERA_COLOURS, ObservationLayout
from policies import ChainController, controller, schemas
from policies.params import DEFAULT_PARAMS as D

MEMORY = ("behaviour", "follow", "homeward", "look", "circle_sign", "turn_steps", "turn_sign")
OTHER_PARAMS = dict(chain_spacing=0.27, spacing_deadband=0.02, orbit_radius=0.22, align_gain=0.9, tail_prey_pull=0.2,
                    finished_reach=0.375, prey_join_distance=0.375, nest_look_steps=40)
"""A second set of the unpublished distances and gains: the kernels must follow the reference for any set."""
THRESHOLDS = (controller.PREY_FINISH_DISTANCE, controller.FINISHED_HOLD, controller.REACHED,
              controller.NEST_ARRIVAL, D.chain_spacing, D.chain_spacing - D.spacing_deadband, D.finished_reach,
              schemas.SUCCESSOR_DISTANCE, OTHER_PARAMS["chain_spacing"], OTHER_PARAMS["finished_reach"],
              OTHER_PARAMS["chain_spacing"] - OTHER_PARAMS["spacing_deadband"], D.prey_join_distance)


def pair(layout: ObservationLayout, agents: list[str], seed: int, p: tuple[float, float] = (0.125, 0.004),
         params: dict | None = None):
    """A numpy-reference controller and a kernel controller, reset alike."""
    reference = ChainController(*p, layout=layout, use_kernels=False, **(params or {}))
    fast = ChainController(*p, layout=layout, **(params or {}))
    reference.reset(agents, seed)
    fast.reset(agents, seed)
    return reference, fast


def assert_same_step(reference: ChainController, fast: ChainController, observations: dict) -> dict:
    expected = reference.act(observations)
    got = fast.act(observations)
    for agent in reference.agents:
        np.testing.assert_array_equal(got[agent], expected[agent], err_msg=f"action of {agent}")
    for name in MEMORY:
        np.testing.assert_array_equal(getattr(fast, name), getattr(reference, name), err_msg=name)
    return expected


@pytest.mark.parametrize("fields, seed, steps, params", [
    (dict(n_robots=10, prey_distance=0.6), 0, 2500, None),
    (dict(n_robots=10, prey_distance=1.8), 1, 2500, None),
    (dict(n_robots=20, prey_distance=1.2), 2, 1500, None),
    (dict(n_robots=5, prey_distance=None), 3, 1500, None),
    (dict(n_robots=8, prey_distance=1.2, ir_count=8, blobs_per_colour=2), 4, 1500, None),
    (dict(n_robots=10, prey_distance=0.6), 5, 2500, OTHER_PARAMS),
    (dict(n_robots=10, prey_distance=1.8), 6, 2500, dict(nest_look_steps=80)),
])
def test_episodes_driven_side_by_side_are_identical(fields, seed, steps, params):
    env = chainenv.parallel_env(**fields)
    observations, _ = env.reset(seed=seed)
    reference, fast = pair(env.layout, env.possible_agents, seed, (0.5, 0.01), params)  # many switches
    seen = set()
    for _ in range(steps):
        actions = assert_same_step(reference, fast, observations)
        seen.update(reference.behaviour.tolist())
        observations, *_ = env.step(actions)
        if not env.agents:
            break
    assert seen >= {controller.SEARCH, controller.EXPLORE, controller.CHAIN}, seen


@st.composite
def observation_stacks(draw) -> tuple[ObservationLayout, np.ndarray]:
    """n observations with random IR and blobs; distances often exactly on a controller threshold (which only float64
    observations can hold: a float32 is never equal to 0.3 or 0.26 as float64)."""
    layout = draw(st.sampled_from([ObservationLayout(15, 4), ObservationLayout(8, 2), ObservationLayout(15, 1)]))
    n = draw(st.integers(1, 12))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    obs = np.zeros((n, layout.size), dtype=draw(st.sampled_from([np.float32, np.float64])))
    obs[:, layout.ir] = rng.uniform(0.0, 1.0, (n, layout.ir_count)) * (rng.random((n, layout.ir_count)) < 0.3)
    candidates = np.array(THRESHOLDS + (0.05, 0.6, 0.9))
    obs[:, layout.ir][rng.random((n, layout.ir_count)) < 0.1] = schemas.OBSTACLE_IR
    for i in range(n):
        for colour in CAMERA_COLOURS:
            count = rng.integers(0, layout.blobs_per_colour + 1) * (rng.random() < 0.7)
            exact = rng.random(count) < 0.5
            distances = np.sort(np.where(exact, rng.choice(candidates, count), rng.uniform(0.05, 1.0, count)))
            bearings = rng.choice([0.0, np.pi / 2, np.pi, 2.0], count) if rng.random() < 0.3 \
                else rng.uniform(-np.pi, np.pi, count)
            records = np.stack([np.cos(bearings), np.sin(bearings), distances, np.ones(count)], axis=1)
            start = layout.blobs(colour).start
            obs[i, start:start + count * BLOB_FIELDS] = records.reshape(-1)
        obs[i, layout.own_led.start + rng.integers(0, 4)] = 1.0
    return layout, obs


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(observation_stacks(), st.integers(0, 2**32 - 1), st.sampled_from([(0.125, 0.004), (1.0, 1.0), (0.5, 0.5)]),
       st.sampled_from([None, OTHER_PARAMS]))
def test_one_step_from_random_memory_is_identical(stack, seed, p, params):
    layout, obs = stack
    n = len(obs)
    agents = [f"robot_{i}" for i in range(n)]
    reference, fast = pair(layout, agents, seed, p, params)
    rng = np.random.default_rng(seed)
    memory = {"behaviour": rng.integers(0, 4, n), "follow": rng.integers(0, 4, n),
              "homeward": rng.random(n) < 0.5, "look": rng.integers(0, 3, n), "circle_sign": rng.choice([-1.0, 1.0], n),
              "turn_steps": rng.integers(0, 3, n), "turn_sign": rng.choice([-1.0, 1.0], n)}
    for c in (reference, fast):
        for name, value in memory.items():
            setattr(c, name, value.copy())
    observations = dict(zip(agents, obs))
    for _ in range(3):  # the second and third steps start from the memory the first one left
        assert_same_step(reference, fast, observations)
