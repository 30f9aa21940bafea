"""The env against PettingZoo's own API tests, plus seeding, pickling and bad input."""

import pickle

import cloudpickle
import numpy as np
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test

import chainenv
from chainenv import Scene, make_action


@pytest.mark.parametrize("fields", [dict(n_robots=1, prey_distance=0.6), dict(n_robots=10),
                                    dict(n_robots=5, prey_distance=None, reward="shaped")])
def test_parallel_api(fields):
    parallel_api_test(chainenv.parallel_env(**fields), num_cycles=200)


def test_aec_api():
    api_test(chainenv.env(n_robots=3), num_cycles=50)


def test_max_cycles():
    max_cycles_test(chainenv)


def test_agents_and_spaces():
    env = chainenv.parallel_env(n_robots=4)
    obs, infos = env.reset(seed=3)
    assert env.agents == [f"robot_{i}" for i in range(4)]
    for agent in env.agents:
        assert env.observation_space(agent).contains(obs[agent])
        assert env.action_space(agent).shape == (6,)
        assert infos[agent]["path"] is False
    assert env.metadata["is_parallelizable"] and "rgb_array" in env.metadata["render_modes"]


def run_episode(env, seed, steps, action_seed=0):
    """Observations and rewards of `steps` steps under a fixed random action sequence."""
    obs, _ = env.reset(seed=seed)
    action_rng = np.random.default_rng(action_seed)
    trace = [np.stack(list(obs.values()))]
    for _ in range(steps):
        actions = {a: action_rng.uniform(-1, 1, 6).astype(np.float32) for a in env.agents}
        obs, rewards, *_ = env.step(actions)
        trace.append(np.stack(list(obs.values())))
    return np.stack(trace), env.world_state


@pytest.mark.parametrize("seed", [0, 7, 123])
def test_same_seed_gives_identical_episode(seed):
    first, state_a = run_episode(chainenv.parallel_env(n_robots=6), seed, 1000)
    second, state_b = run_episode(chainenv.parallel_env(n_robots=6), seed, 1000)
    assert np.array_equal(first, second)
    assert np.array_equal(state_a.positions, state_b.positions)
    assert np.array_equal(state_a.ranges, state_b.ranges) and np.array_equal(state_a.prey, state_b.prey)


def test_seed_resets_everything_random_and_other_seeds_differ():
    env = chainenv.parallel_env(n_robots=6)
    first, _ = run_episode(env, 5, 50)
    again, _ = run_episode(env, 5, 50)  # the same env object, reseeded
    other, _ = run_episode(env, 6, 50)
    assert np.array_equal(first, again)
    assert not np.array_equal(first[0], other[0])


def test_unseeded_resets_continue_the_stream():
    env = chainenv.parallel_env(n_robots=3)
    env.reset(seed=1)
    a = env.world_state.positions
    env.reset()
    b = env.world_state.positions
    assert not np.array_equal(a, b)


@pytest.mark.parametrize("dumps, loads", [(pickle.dumps, pickle.loads), (cloudpickle.dumps, cloudpickle.loads)])
def test_copies_do_not_share_an_rng_stream(dumps, loads):
    env = chainenv.parallel_env(n_robots=5, prey_distance=1.2)
    env.reset()
    copy = loads(dumps(env))
    env.reset()
    copy.reset()
    assert copy.config == env.config
    assert not np.array_equal(copy.world_state.positions, env.world_state.positions)
    copy.reset(seed=9)
    env.reset(seed=9)
    assert np.array_equal(copy.world_state.positions, env.world_state.positions)


def test_step_before_reset_is_refused():
    env = chainenv.parallel_env(n_robots=2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({a: np.zeros(6) for a in env.possible_agents})


def actions_for(env, **override):
    actions = {a: make_action(0.0, 0.0, "off") for a in env.agents}
    actions.update(override)
    return actions


@pytest.mark.parametrize("bad, words", [
    (np.array([np.nan, 0, 0, 0, 0, 0]), "robot_1 is not finite"),
    (np.array([np.inf, 0, 0, 0, 0, 0]), "robot_1 is not finite"),
    (np.zeros(5), "robot_1 has shape (5,)"),
    (np.zeros((2, 6)), "robot_1 has shape (2, 6)"),
    ("forward", "robot_1 is not numeric"),
    (None, "robot_1 is not numeric"),
])
def test_bad_action_names_the_agent(bad, words):
    env = chainenv.parallel_env(n_robots=3)
    env.reset(seed=0)
    with pytest.raises(ValueError) as err:
        env.step(actions_for(env, robot_1=bad))
    assert words in str(err.value)


def test_missing_and_unknown_agents_are_refused():
    env = chainenv.parallel_env(n_robots=3)
    env.reset(seed=0)
    actions = actions_for(env)
    del actions["robot_2"]
    with pytest.raises(ValueError, match="robot_2"):
        env.step(actions)
    with pytest.raises(ValueError, match="robot_9"):
        env.step(actions_for(env, robot_9=np.zeros(6)))
    with pytest.raises(ValueError, match="unknown agent 'robot_9'"):
        env.action_space("robot_9")


def test_refused_step_leaves_the_episode_untouched():
    env = chainenv.parallel_env(n_robots=3)
    env.reset(seed=0)
    before = env.world_state
    with pytest.raises(ValueError):
        env.step(actions_for(env, robot_0=np.full(6, np.nan)))
    after = env.world_state
    assert after.time == before.time and np.array_equal(after.positions, before.positions)


def test_out_of_range_actions_are_clipped():
    scene = Scene(positions=np.array([[0.0, -1.0]]), headings=np.array([0.0]))
    fast, slow = chainenv.parallel_env(n_robots=1), chainenv.parallel_env(n_robots=1)
    fast.reset(seed=0, options={"scene": scene})
    slow.reset(seed=0, options={"scene": scene})
    for _ in range(10):
        fast.step({"robot_0": np.array([50.0, 50.0, 0, 0, 0, 0])})
        slow.step({"robot_0": np.array([1.0, 1.0, 0, 0, 0, 0])})
    assert np.allclose(fast.world_state.positions, slow.world_state.positions)


def test_led_is_the_argmax_of_the_scores_and_is_observed():
    env = chainenv.parallel_env(n_robots=2)
    env.reset(seed=0)
    obs, *_ = env.step({"robot_0": make_action(0, 0, "yellow"), "robot_1": make_action(0, 0, chainenv.Led.BLUE)})
    assert list(env.world_state.leds) == [chainenv.Led.YELLOW, chainenv.Led.BLUE]
    assert env.layout.led_of(obs["robot_0"]) == chainenv.Led.YELLOW


def test_world_state_is_read_only():
    env = chainenv.parallel_env(n_robots=2)
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.world_state.positions[0, 0] = 1.0


def test_bad_render_mode_and_bad_scene():
    with pytest.raises(ValueError, match="render_mode 'video'"):
        chainenv.parallel_env(render_mode="video")
    env = chainenv.parallel_env(n_robots=2)
    with pytest.raises(ValueError, match="scene positions"):
        env.reset(options={"scene": Scene(positions=np.zeros((3, 2)), headings=np.zeros(2))})


def test_pettingzoo_render_test():
    pytest.importorskip("pygame", reason="render_test opens the human window too (the render extra)")
    from pettingzoo.test import render_test

    def has_path_colour_or_floor(frame):
        return frame.shape == (600, 600, 3) and frame.std() > 0  # a picture, not a blank image

    render_test(lambda render_mode=None: chainenv.env(n_robots=4, render_mode=render_mode),
                custom_tests={"rgb_array": has_path_colour_or_floor})


def test_render_shows_robots_where_the_world_has_them():
    env = chainenv.parallel_env(n_robots=3, render_mode="rgb_array")
    env.reset(seed=4)
    frame = env.render()
    from chainenv.render import ROBOT_BODY
    for x, y in env.world_state.positions:
        col, row = int((x + 2.5) * 120), int((2.5 - y) * 120)
        patch = frame[row - 6:row + 7, col - 6:col + 7].reshape(-1, 3)
        assert (patch == ROBOT_BODY).all(axis=1).any()
