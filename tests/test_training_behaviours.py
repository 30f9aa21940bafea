"""The behaviour-level action wrapper: each primitive on hand-placed scenes, its spaces and its seeding."""

import numpy as np
import pytest

import chainenv
from chainenv import Led, Scene
from policies.behaviour_wrapper import BehaviourActions, Primitive

NO_NOISE = dict(ir_noise=0.0, camera_bearing_noise=0.0, camera_distance_noise=0.0)
RANGES = (0.8, 0.5, 0.5, 0.5)  # red, blue, green, yellow


def placed(positions, prey=None, headings=None, seed=0):
    """A wrapped env reset to robots at `positions` (heading 0 unless given)."""
    positions = np.asarray(positions, dtype=float)
    n = len(positions)
    env = BehaviourActions(chainenv.parallel_env(
        n_robots=n, prey_distance=None if prey is None else float(np.hypot(*prey)), **NO_NOISE))
    scene = Scene(positions=positions, headings=np.zeros(n) if headings is None else np.asarray(headings),
                  prey=None if prey is None else np.asarray(prey, dtype=float), ranges=np.tile(RANGES, (n, 1)))
    env.reset(seed=seed, options={"scene": scene})
    return env


def run(env, primitives, steps):
    """Step with fixed primitives per robot; returns the world state after the last step."""
    for _ in range(steps):
        env.step(dict(zip(env.possible_agents, primitives)))
    return env.world_state


def test_action_space_is_discrete_five_and_bad_primitives_are_refused():
    env = placed([[1.0, 1.0]])
    assert env.action_space("robot_0").n == len(Primitive) == 5
    assert env.observation_space("robot_0") == env.unwrapped.observation_space("robot_0")
    assert env.action_spaces == {"robot_0": env.action_space("robot_0")}  # the wrapper's, not the env's Box
    assert env.observation_spaces == env.unwrapped.observation_spaces
    with pytest.raises(ValueError, match="primitives"):
        env.step({"robot_0": 7})
    with pytest.raises(ValueError, match="no action"):
        env.step({})


def test_hold_next_to_the_nest_shows_green_and_settles_at_chain_spacing():
    env = placed([[0.45, 0.0]], headings=[np.pi / 2])
    state = run(env, [Primitive.HOLD], 150)
    assert state.leds[0] == Led.GREEN
    assert 0.25 <= np.hypot(*state.positions[0]) <= 0.31


def test_holding_robots_in_a_line_show_the_chain_colours_outward_from_the_nest():
    env = placed([[0.3, 0.0], [0.6, 0.0], [0.9, 0.0]])  # each sees only its inner neighbour (ranges 0.5 m)
    state = run(env, [Primitive.HOLD] * 3, 4)  # each lights up one step after its inner neighbour
    assert state.leds.tolist() == [Led.GREEN, Led.YELLOW, Led.BLUE]


def test_approach_prey_reduces_the_distance_to_the_prey():
    env = placed([[-0.1, 0.9]], prey=(0.5, 0.9), headings=[np.pi])  # prey 0.6 m behind the robot, in view
    before = np.hypot(*(env.world_state.positions[0] - env.world_state.prey))
    state = run(env, [Primitive.APPROACH_PREY], 40)
    after = np.hypot(*(state.positions[0] - state.prey))
    assert after < before - 0.2
    assert state.leds[0] == Led.OFF


def test_outward_passes_from_the_nest_to_the_green_member_and_homeward_back():
    env = placed([[0.25, 0.05], [0.25, 0.3]])  # nest 0.25 m from robot 0 (precise range)
    env.step({"robot_0": Primitive.OUTWARD, "robot_1": Primitive.HOLD})  # robot 1 starts showing green
    env.step({"robot_0": Primitive.OUTWARD, "robot_1": Primitive.HOLD})
    assert env.executor.follow[0] == Led.GREEN  # nest reached (< 0.35 m) and green in view: go on
    env.step({"robot_0": Primitive.HOMEWARD, "robot_1": Primitive.HOLD})
    assert env.executor.follow[0] == Led.BLUE  # green reached: back towards blue


def test_search_walks_straight_in_the_open_and_turns_on_the_spot_at_a_wall():
    env = placed([[0.0, 1.5], [2.35, -1.0]])  # robot 1 faces the east wall 0.09 m ahead
    run(env, [Primitive.SEARCH, Primitive.SEARCH], 1)
    state = env.world_state
    assert state.positions[0][0] > 0.0 and abs(state.positions[0][1] - 1.5) < 1e-3  # straight ahead
    assert np.hypot(*(state.positions[1] - [2.35, -1.0])) < 0.01 and state.headings[1] != 0.0


def test_same_seed_same_primitives_same_episode():
    def trajectory(seed):
        env = BehaviourActions(chainenv.parallel_env(n_robots=4, prey_distance=0.6))
        env.reset(seed=seed)
        rng = np.random.default_rng(0)
        for _ in range(150):
            env.step({a: int(rng.integers(5)) for a in env.possible_agents})
        return env.world_state.positions

    assert np.array_equal(trajectory(2), trajectory(2))
    assert not np.array_equal(trajectory(2), trajectory(3))


def test_decision_steps_run_one_choice_for_k_control_steps_and_sum_the_rewards():
    k = 8
    fields = dict(n_robots=3, prey_distance=0.6, reward="shaped")
    wrapped = BehaviourActions(chainenv.parallel_env(**fields), decision_steps=k)
    single = BehaviourActions(chainenv.parallel_env(**fields))
    wrapped.reset(seed=4)
    single.reset(seed=4)
    choices = dict(zip(wrapped.possible_agents, [Primitive.SEARCH, Primitive.HOLD, Primitive.APPROACH_PREY]))
    observations, rewards, *_ , infos = wrapped.step(choices)
    summed = 0.0
    for _ in range(k):
        expected_obs, step_rewards, *_ , expected_infos = single.step(choices)
        summed += step_rewards["robot_0"]
    assert infos["robot_0"]["time"] == expected_infos["robot_0"]["time"] == pytest.approx(k * 0.12)
    np.testing.assert_array_equal(observations["robot_1"], expected_obs["robot_1"])
    assert rewards["robot_0"] == pytest.approx(summed)
    np.testing.assert_array_equal(wrapped.world_state.positions, single.world_state.positions)


def test_decision_steps_stop_at_the_end_of_the_episode():
    env = BehaviourActions(chainenv.parallel_env(n_robots=2, prey_distance=0.6, max_cycles=10), decision_steps=4)
    env.reset(seed=0)
    ends = []
    for _ in range(3):
        *_, terminations, truncations, infos = env.step(dict.fromkeys(env.possible_agents, Primitive.SEARCH))
        ends.append(truncations["robot_0"])
    assert ends == [False, False, True]
    assert not env.agents and infos["robot_0"]["time"] == pytest.approx(10 * 0.12)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_bad_decision_steps_are_refused_by_name(bad):
    with pytest.raises(ValueError, match="decision_steps"):
        BehaviourActions(chainenv.parallel_env(n_robots=2, prey_distance=0.6), decision_steps=bad)
