"""The chain flags a clone's input may end with (`policies.chain_flags`): the finished memory is the controller's
Finished state, the tail flag its tail test, read from the robot's own observations and choices; the compiled
twins (`policies.learned_kernels`) give the same inputs and memory."""

from __future__ import annotations

import numpy as np
import pytest

import chainenv
from chainenv.layout import Led, next_led
from policies import learned_kernels as lk
from policies import schemas
from policies.behaviour_wrapper import Primitive
from policies.chain_flags import (FINISHED_HOLD, HOLDING, NOT_HOLDING, flag_inputs, hold_memory, leave_tests,
                                  prey_in_reach, tail_test)
from policies.controller import CHAIN, FINISHED, FOLDED, ChainController
from policies.perception import Perception
from policies.protocol import default_policy_seed
from training.clone_data import primitive_labels, record


def _controller_episode(seed: int, steps: int):
    """A controller-driven (10, 0.6) episode: per step the observations, the controller's labels, behaviour and
    followed colours after the step's transitions."""
    env = chainenv.parallel_env(n_robots=10, prey_distance=0.6)
    observations, _ = env.reset(seed=seed)
    controller = ChainController(layout=env.layout)
    controller.reset(env.possible_agents, seed=default_policy_seed(seed))
    prey_valid = env.layout.blobs("red").start + 3
    for _ in range(steps):
        obs = np.stack([observations[a] for a in env.possible_agents])
        actions = controller.act(observations)
        labels = primitive_labels(controller.behaviour, controller.homeward, obs[:, prey_valid] > 0.5)
        yield env.layout, obs, labels, controller.behaviour.copy(), controller.follow.copy()
        observations, _, terminations, truncations, _ = env.step(actions)
        if any(terminations.values()) or any(truncations.values()):
            return


def test_the_finished_memory_is_the_controllers_finished_state_and_the_tail_flag_its_tail_test():
    """Kept from the controller's own choices (its primitive labels) and observations, the memory is FINISHED_HOLD
    exactly where the controller is Finished, at every step; the tail flag of a member showing its chain colour
    is the controller's tail test with the colour it follows."""
    finished_seen = tails = members = 0
    for seed in (0, 1):
        state = np.zeros(10, dtype=np.int8)
        for layout, obs, labels, behaviour, follow in _controller_episode(seed, 3000):
            state = hold_memory(state, labels, prey_in_reach(obs, layout))
            np.testing.assert_array_equal(state == FINISHED_HOLD, behaviour == FINISHED)
            finished_seen += int((behaviour == FINISHED).sum())
            # a member that showed its colour on the last step (the observation's own LED is last step's)
            shown = (behaviour == CHAIN) & (layout.led_of(obs) == next_led(follow))
            p = Perception.from_observations(obs, layout)
            controller_tail = p.sees(follow) & ~schemas.has_successor(p, follow)
            np.testing.assert_array_equal(tail_test(obs, layout)[shown], controller_tail[shown])
            bend = np.sum(p.toward(follow) * p.toward(next_led(next_led(follow))), axis=1)
            controller_folded = p.sees(follow) & schemas.has_successor(p, follow) & (bend > np.cos(FOLDED))
            np.testing.assert_array_equal(leave_tests(obs, layout)[shown],
                                          np.stack([~p.sees(follow), controller_folded], axis=1)[shown])
            members += int(shown.sum())
            tails += int((shown & controller_tail).sum())
    assert finished_seen > 0 and members > tails > 0  # both flags were on and off


def test_the_tail_flag_needs_a_lit_led_the_previous_colour_and_no_successor():
    layout = chainenv.parallel_env().layout
    obs = np.zeros((4, layout.size), dtype=np.float32)
    green, blue, yellow = (layout.blobs(c).start for c in ("green", "blue", "yellow"))
    own = layout.own_led.start
    obs[:, own + Led.GREEN] = 1.0  # every robot shows green: it follows blue, its successor shows yellow
    obs[[0, 1, 3], blue + 2], obs[[0, 1, 3], blue + 3] = 0.3, 1.0  # robots 0, 1 and 3 see blue at 0.3 m
    obs[1, yellow + 2], obs[1, yellow + 3] = 0.35, 1.0  # robot 1 has a successor (within 0.40 m)
    obs[3, own + Led.GREEN], obs[3, own + Led.OFF] = 0.0, 1.0  # robot 3's LED is off
    obs[2, green + 2], obs[2, green + 3] = 0.3, 1.0  # robot 2 sees only its own colour
    assert tail_test(obs, layout).tolist() == [True, False, False, False]
    assert flag_inputs(obs, layout, np.array([2, 1, 0, 0], dtype=np.int8), True, False).tolist() == [
        [1.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]


def test_the_leave_tests_say_previous_lost_and_folded_from_the_bearings():
    layout = chainenv.parallel_env().layout
    obs = np.zeros((4, layout.size), dtype=np.float32)
    blue, yellow = layout.blobs("blue").start, layout.blobs("yellow").start
    obs[:, layout.own_led.start + Led.GREEN] = 1.0  # green members: blue before them, yellow after
    for robot, seen, successor_degrees in ((0, True, 30.0), (1, True, 120.0), (2, False, 30.0), (3, True, None)):
        if seen:
            obs[robot, blue:blue + 4] = (1.0, 0.0, 0.3, 1.0)  # cos, sin, distance, valid: straight ahead
        if successor_degrees is not None:
            angle = np.radians(successor_degrees)
            obs[robot, yellow:yellow + 4] = (np.cos(angle), np.sin(angle), 0.3, 1.0)
    assert leave_tests(obs, layout).tolist() == [[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]


def test_the_hold_memory_begins_with_a_hold_keeps_while_it_lasts_and_ends_with_it():
    state = np.zeros(3, dtype=np.int8)
    hold, search = Primitive.HOLD, Primitive.SEARCH
    state = hold_memory(state, np.array([hold, hold, search]), np.array([True, False, True]))
    assert state.tolist() == [FINISHED_HOLD, HOLDING, NOT_HOLDING]
    state = hold_memory(state, np.array([hold, hold, hold]), np.array([False, True, False]))
    assert state.tolist() == [FINISHED_HOLD, HOLDING, HOLDING]  # a HOLD that goes on keeps its state
    state = hold_memory(state, np.array([search, hold, hold]), np.array([True, True, True]))
    assert state.tolist() == [NOT_HOLDING, HOLDING, HOLDING]


@pytest.mark.parametrize("seed", [0, 3])
def test_the_compiled_inputs_and_memory_are_the_numpy_ones(seed):
    """On a controller-driven recording where both flags fire: `learned_kernels.model_input` builds the rows that
    `training.imitation.features` builds, and `update_hold_memory` keeps the memory `record` kept."""
    pytest.importorskip("stable_baselines3", reason="the training features need the `train` extra")
    from policies.learned import ModelCard
    from training.imitation import features

    data = record(10, 0.6, [seed], 200.0)
    layout = chainenv.parallel_env().layout
    card = ModelCard.for_layout(layout, "behaviours", previous_primitive=True, schema_params="controller",
                                chain_flags=True, leave_tests=True)
    expected = features(data, card, 10)
    assert expected[:, -4:].any(axis=0).sum() >= 3  # finished, tail, previous lost (folding is rare at D = 0.6)
    inputs = np.zeros((10, card.input_size), dtype=np.float32)
    state = np.zeros(10, dtype=np.int8)
    for step in range(len(data) // 10):
        rows = slice(10 * step, 10 * step + 10)
        np.testing.assert_array_equal(state, data.hold_state[rows])
        obs = data.observations[rows]
        lk.model_input(obs, np.maximum(data.previous[rows], 0), step > 0, True, state, True, True, layout.ir_count,
                       layout.blobs_per_colour, inputs, 0)
        np.testing.assert_array_equal(inputs, expected[rows], err_msg=f"step {step}")
        lk.update_hold_memory(obs, data.primitives[rows], layout.ir_count, layout.blobs_per_colour, state)
