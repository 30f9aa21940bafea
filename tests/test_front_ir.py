"""The front IR sensors come from the layout's sensor directions (ObservationLayout.front_ir), for any ir_count,
and both the controller and the behaviour executor turn away only from what lies in front."""

import numpy as np
import pytest

import chainenv
from chainenv import ObservationLayout, Scene
from chainenv.layout import FRONT_IR_HALF_ANGLE
from policies.behaviour_wrapper import BehaviourExecutor, Primitive
from policies.controller import ChainController


def test_fifteen_sensors_give_the_papers_five():
    assert ObservationLayout(ir_count=15, blobs_per_colour=4).front_ir.tolist() == [13, 14, 0, 1, 2]


@pytest.mark.parametrize("ir_count", range(1, 41))
def test_front_sensors_are_exactly_those_within_the_half_angle(ir_count):
    layout = ObservationLayout(ir_count=ir_count, blobs_per_colour=4)
    degrees = 360.0 * np.arange(ir_count) / ir_count
    off_ahead = np.minimum(degrees, 360.0 - degrees)
    expected = set(np.flatnonzero(off_ahead <= FRONT_IR_HALF_ANGLE + 1e-9).tolist())
    assert set(layout.front_ir.tolist()) == expected
    assert layout.front_ir.dtype == np.int64 and len(set(layout.front_ir.tolist())) == len(layout.front_ir)


def searcher_beside_an_obstacle(bearing_degrees):
    """Observations of robot 0 (8 IR sensors, heading +x) with robot 1 close at `bearing_degrees` from its heading."""
    env = chainenv.parallel_env(n_robots=2, prey_distance=None, ir_count=8, ir_noise=0.0)
    bearing = np.radians(bearing_degrees)
    positions = np.array([[1.0, 1.0], [1.0 + 0.15 * np.cos(bearing), 1.0 + 0.15 * np.sin(bearing)]])
    obs, _ = env.reset(seed=0, options={"scene": Scene(positions=positions, headings=np.zeros(2))})
    assert obs["robot_0"][env.layout.ir].max() > 0.2  # close enough to block a searcher if it were in front
    return env, obs


@pytest.mark.parametrize("bearing, blocked", [(225, False), (270, False), (180, False), (0, True), (45, True)])
@pytest.mark.parametrize("use_kernels", [True, False])
def test_controller_turns_only_at_obstacles_in_front(bearing, blocked, use_kernels):
    env, obs = searcher_beside_an_obstacle(bearing)
    controller = ChainController(layout=env.layout, use_kernels=use_kernels)
    controller.reset(env.possible_agents, seed=0)
    controller.act(obs)
    assert (controller.turn_steps[0] > 0) == blocked


@pytest.mark.parametrize("bearing, blocked", [(225, False), (270, False), (0, True), (315, True)])
def test_behaviour_executor_turns_only_at_obstacles_in_front(bearing, blocked):
    env, obs = searcher_beside_an_obstacle(bearing)
    executor = BehaviourExecutor(env.layout)
    executor.reset(2, seed=0)
    executor(np.stack([obs[a] for a in env.possible_agents]), np.full(2, Primitive.SEARCH))
    assert (executor.turn_steps[0] > 0) == blocked
