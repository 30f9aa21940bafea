"""The env against PettingZoo's own API tests, plus seeding, pickling and bad input."""

import pickle
import sys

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
    fast, slow = (chainenv.parallel_env(n_robots=1, prey_distance=None) for _ in range(2))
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


# --- the global state (issue 14) ---

def test_state_is_the_true_world_in_its_layout():
    env = chainenv.parallel_env(n_robots=4, prey_distance=1.2)
    env.reset(seed=2)
    for _ in range(10):
        env.step({a: make_action(1.0, 0.6, "green") for a in env.agents})
    state, world = env.state(), env.world_state
    layout = env.state_layout
    assert state.dtype == np.float32 and state.shape == env.state_space.shape == (layout.size,)
    assert env.state_space.contains(state)
    robot = layout.robot_view(state)  # (n, robot_size)
    assert robot.shape == (4, layout.robot_size)
    assert np.allclose(layout.robot_view(state, "position"), world.positions, atol=1e-6)
    assert np.allclose(layout.robot_view(state, "heading"),
                       np.stack([np.cos(world.headings), np.sin(world.headings)], axis=1), atol=1e-6)
    bodies = env._world.bodies  # pymunk, the physics of record
    assert np.allclose(layout.robot_view(state, "velocity"), [tuple(b.velocity) for b in bodies], atol=1e-6)
    assert np.allclose(layout.robot_view(state, "spin")[:, 0], [b.angular_velocity for b in bodies], atol=1e-6)
    assert np.linalg.norm(world.velocities, axis=1).min() > 0.05  # moving: the velocities are not zeros
    assert np.array_equal(np.argmax(layout.robot_view(state, "led"), axis=1), world.leds)
    assert np.allclose(layout.robot_view(state, "ranges"), world.ranges, atol=1e-6)
    assert np.allclose(state[layout.field("prey")], world.prey) and state[layout.field("has_prey")] == 1
    assert np.array_equal(state[layout.field("nest")], [0, 0])
    assert state[layout.field("time")] == pytest.approx(1.2)


def test_state_tracks_the_path_and_how_long_it_held():
    env = chainenv.parallel_env(n_robots=1, prey_distance=0.6, success_hold_time=1.2)
    env.reset(seed=0, options={"scene": Scene(positions=np.array([[0.3, 0.0]]), headings=np.zeros(1),
                                              prey=np.array([0.6, 0.0]), ranges=np.array([[0.8, 0.5, 0.5, 0.5]]))})
    layout = env.state_layout
    assert env.state()[layout.field("path")] == 0 and env.state()[layout.field("path_held")] == 0
    for step in range(1, 6):
        env.step({"robot_0": make_action(0, 0, "green")})  # the path forms at step 1
        assert env.state()[layout.field("path")] == 1
        assert env.state()[layout.field("path_held")] == pytest.approx(0.12 * (step - 1), abs=1e-5)


def test_state_without_prey_and_before_reset():
    env = chainenv.parallel_env(n_robots=2, prey_distance=None)
    with pytest.raises(RuntimeError, match="reset"):
        env.state()
    env.reset(seed=0)
    state = env.state()
    assert state[env.state_layout.field("has_prey")] == 0 and not state[env.state_layout.field("prey")].any()
    assert env.state_space.contains(state)


@pytest.mark.parametrize("fields", [dict(n_robots=3), dict(n_robots=2, prey_distance=None, ir_count=8)])
def test_pettingzoo_state_test(fields):
    from pettingzoo.test import state_test

    state_test(chainenv.env(**fields), chainenv.parallel_env(**fields), num_cycles=20)


def test_state_layout_is_documented_field_by_field():
    from chainenv.layout import ROBOT_STATE_FIELDS, WORLD_STATE_FIELDS

    doc = chainenv.StateLayout.__doc__
    for name, _ in ROBOT_STATE_FIELDS + WORLD_STATE_FIELDS:
        assert f"{name} (" in doc, name
    with pytest.raises(ValueError, match="unknown state field 'speed'"):
        chainenv.StateLayout(3).field("speed")


# --- infos with a fixed type per key (issue 14) ---

def infos_of_an_episode_with_a_path():
    env = chainenv.parallel_env(n_robots=2, prey_distance=0.6, success_hold_time=0.6)
    scene = Scene(positions=np.array([[0.3, 0.0], [-1.0, -1.0]]), headings=np.zeros(2), prey=np.array([0.6, 0.0]),
                  ranges=np.tile([0.8, 0.5, 0.5, 0.5], (2, 1)))
    _, info = env.reset(seed=0, options={"scene": scene})
    seen = [info]
    for led in ["off", "off", "green", "off", "green", "green", "green", "green", "green", "green"]:
        *_, info = env.step({"robot_0": make_action(0, 0, led), "robot_1": make_action(0, 0, "off")})
        seen.append(info)
    return env, seen


def test_infos_have_one_type_and_shape_per_key_and_no_none():
    env, seen = infos_of_an_episode_with_a_path()
    assert not env.agents  # the episode ended in success, so every stage of the infos was seen
    first = seen[0]["robot_0"]
    for infos in seen:
        for agent in env.possible_agents:
            info = infos[agent]
            assert info.keys() == first.keys()
            for key, value in info.items():
                assert value is not None, key
                assert type(value) is type(first[key]), key
                assert np.shape(value) == np.shape(first[key]), key
    assert first["path_robots"].dtype == np.int64 and first["path_robots"].shape == (2,)
    stacked = {key: np.stack([infos["robot_0"][key] for infos in seen]) for key in first}  # every key stacks
    assert stacked["path_robots"].shape == (len(seen), 2)
    assert list(stacked["path"]) == [False, False, False, True, False] + [True] * 6
    assert stacked["path_robots"][3].tolist() == [0, chainenv.NO_ROBOT]
    assert stacked["path_robots"][4].tolist() == [chainenv.NO_ROBOT] * 2
    assert stacked["first_path_time"][:3].tolist() == [chainenv.NOT_YET] * 3
    assert stacked["first_path_time"][3:] == pytest.approx(0.36)
    assert stacked["path_since"].tolist()[4] == chainenv.NOT_YET and stacked["path_since"][5] == pytest.approx(0.6)
    assert stacked["completion_time"][:-1].tolist() == [chainenv.NOT_YET] * 10
    assert stacked["completion_time"][-1] == pytest.approx(0.6)


def test_info_helpers_give_none_for_not_yet():
    assert chainenv.reached(chainenv.NOT_YET) is None and chainenv.reached(0.0) == 0.0
    assert chainenv.path_of(np.array([3, 1, -1, -1])) == (3, 1)
    assert chainenv.path_of(np.full(4, chainenv.NO_ROBOT)) is None


def test_pettingzoo_seed_test_compares_infos():
    from pettingzoo.test import parallel_seed_test

    parallel_seed_test(lambda: chainenv.parallel_env(n_robots=3, prey_distance=0.6), num_cycles=100)


# --- PettingZoo attributes and the spec (issue 14) ---

def test_space_dicts_are_the_per_agent_spaces():
    env = chainenv.parallel_env(n_robots=3)
    assert list(env.observation_spaces) == list(env.action_spaces) == env.possible_agents
    for agent in env.possible_agents:
        assert env.observation_spaces[agent] is env.observation_space(agent)
        assert env.action_spaces[agent] is env.action_space(agent)


def test_max_cycles_set_after_construction_truncates_and_survives_pickling():
    env = chainenv.parallel_env(n_robots=2, prey_distance=None)
    env.max_cycles = 7
    assert env.config.max_cycles == 7
    for copy in (env, pickle.loads(pickle.dumps(env))):
        copy.reset(seed=0)
        steps = 0
        while copy.agents:
            _, _, terminations, truncations, _ = copy.step({a: make_action(0, 0, "off") for a in copy.agents})
            steps += 1
        assert steps == 7 and all(truncations.values()) and not any(terminations.values())
    with pytest.raises(ValueError, match="'max_cycles' = 0"):
        env.max_cycles = 0


def test_the_class_docstring_is_the_env_spec():
    doc = chainenv.ChainEnv.__doc__
    for part in ("Observation", "Action", "Reward", "Termination", "Truncation", "Infos", "State", "Render"):
        assert f"{part} " in doc or f"{part}:" in doc or f"{part} (" in doc, part
    env = chainenv.parallel_env(n_robots=2)
    _, infos = env.reset(seed=0)
    for key in infos["robot_0"]:
        assert key in doc, key  # every info key is explained
    for method in (chainenv.ChainEnv.reset, chainenv.ChainEnv.step, chainenv.ChainEnv.state):
        assert method.__doc__ and len(method.__doc__) > 40


# --- render_mode="human" refused where it cannot show (issue 14) ---

def test_human_render_without_a_display_is_refused_at_construction(monkeypatch):
    if sys.platform != "linux":
        pytest.skip("display discovery by DISPLAY / WAYLAND_DISPLAY is a Linux matter")
    pytest.importorskip("pygame")
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(RuntimeError, match="no display") as err:
        chainenv.parallel_env(n_robots=2, render_mode="human")
    assert "\n" not in str(err.value) and "rgb_array" in str(err.value)


def test_human_render_with_an_unusable_driver_asked_for_is_refused_at_construction(monkeypatch):
    if sys.platform != "linux":
        pytest.skip("x11 is the Linux display driver")
    pytest.importorskip("pygame")
    for name in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("SDL_VIDEODRIVER", "x11")  # no X server to talk to
    with pytest.raises(RuntimeError, match="no display: SDL says"):
        chainenv.parallel_env(n_robots=2, render_mode="human")


def test_human_render_without_pygame_is_refused_and_rgb_array_still_works(monkeypatch):
    monkeypatch.setitem(sys.modules, "pygame", None)  # `import pygame` now raises ImportError
    with pytest.raises(RuntimeError, match="needs pygame") as err:
        chainenv.parallel_env(n_robots=2, render_mode="human")
    assert "\n" not in str(err.value)
    env = chainenv.parallel_env(n_robots=2, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (600, 600, 3) and frame.dtype == np.uint8 and frame.std() > 0


def test_human_render_with_a_driver_asked_for_by_name_runs(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = chainenv.parallel_env(n_robots=2, render_mode="human")
    env.reset(seed=0)
    assert env.render() is None
    env.close()


# --- the array-level path (issue 12): the same episode as the dict API, without the dicts ---

@pytest.mark.parametrize("fields, seed, steps, end", [
    (dict(n_robots=5, prey_distance=0.6), 2, 1600, "success"),  # a path forms and holds, at step 1,074
    (dict(n_robots=10, prey_distance=1.8), 0, 400, "running"),
    (dict(n_robots=4, prey_distance=None, reward="shaped", max_cycles=300), 2, 400, "truncated"),
])
def test_array_path_gives_the_dict_paths_episode(fields, seed, steps, end):
    """The reference controller drives one env through `step` and one through `step_array`, from the same seeds:
    the same observations (bit for bit), rewards, flags and infos at every step, and the same world at the end."""
    from policies import ChainController

    by_dict, by_array = chainenv.parallel_env(**fields), chainenv.parallel_env(**fields)
    agents = by_dict.possible_agents
    c_dict, c_array = (ChainController(layout=by_dict.layout) for _ in range(2))
    obs_dict, infos = by_dict.reset(seed=seed)
    obs_array, info = by_array.reset_array(seed=seed)
    c_dict.reset(agents, seed)
    c_array.reset(agents, seed)
    how = "running"
    for _ in range(steps):
        assert obs_array.dtype == np.float32 and obs_array.shape == (len(agents), by_dict.layout.size)
        assert np.array_equal(np.stack([obs_dict[a] for a in agents]).view(np.uint32), obs_array.view(np.uint32))
        for agent in agents:
            assert infos[agent].keys() == info.keys()
            assert all(np.array_equal(infos[agent][k], info[k]) for k in info)
        assert by_dict.agents == by_array.agents
        if not by_dict.agents:
            break
        actions = c_dict.act(obs_dict)
        matrix = c_array.act_array(obs_array)
        assert np.array_equal(np.stack([actions[a] for a in agents]), matrix)
        obs_dict, rewards, terminations, truncations, infos = by_dict.step(actions)
        obs_array, reward, terminated, truncated, info = by_array.step_array(matrix)
        assert rewards == dict.fromkeys(agents, reward)
        assert terminations == dict.fromkeys(agents, terminated)
        assert truncations == dict.fromkeys(agents, truncated)
        if terminated or truncated:
            how = "success" if terminated else "truncated"
    assert how == end
    assert np.array_equal(by_dict.world_state.positions, by_array.world_state.positions)
    assert np.array_equal(by_dict.state(), by_array.state())


@pytest.mark.parametrize("bad, words", [
    ([[0.0] * 6] * 3, "actions must be a numpy array of shape (3, 6), got list"),
    (np.full((3, 6), "a"), "actions must be numeric, got dtype <U1"),
    (np.zeros((3, 6), dtype=object), "actions must be numeric, got dtype object"),
    (np.zeros((3, 5)), "actions have shape (3, 5), expected (3, 6): one row of 6 numbers per robot"),
    (np.zeros((2, 6)), "actions have shape (2, 6), expected (3, 6)"),
    (np.zeros(18), "actions have shape (18,), expected (3, 6)"),
    (np.zeros((1, 3, 6)), "actions have shape (1, 3, 6), expected (3, 6)"),
    (np.array([[0.0] * 6, [0, 0, 0, np.nan, 0, 0], [np.inf] * 6]),
     "action of robot_1 is not finite: [0.0, 0.0, 0.0, nan, 0.0, 0.0]"),
    (np.array([[0.0] * 6, [0.0] * 6, [0, -np.inf, 0, 0, 0, 0]], dtype=np.float32),
     "action of robot_2 is not finite: [0.0, -inf, 0.0, 0.0, 0.0, 0.0]"),
])
def test_step_array_refuses_bad_actions_before_anything_moves(bad, words):
    env = chainenv.parallel_env(n_robots=3)
    env.reset_array(seed=0)
    before = env.world_state
    with pytest.raises(ValueError) as error:
        env.step_array(bad)
    assert words in str(error.value) and "\n" not in str(error.value)
    after = env.world_state
    assert after.time == before.time and np.array_equal(after.positions, before.positions)


def test_step_array_takes_every_numeric_dtype_as_the_dict_api_does():
    env, twin = chainenv.parallel_env(n_robots=3), chainenv.parallel_env(n_robots=3)
    env.reset_array(seed=4)
    twin.reset(seed=4)
    for matrix in (np.ones((3, 6), dtype=np.int8), np.ones((3, 6), dtype=bool), np.full((3, 6), 2.5, np.float16),
                   np.random.default_rng(0).uniform(-2, 2, (3, 6))):
        obs, *_ = env.step_array(matrix)
        twin_obs, *_ = twin.step(dict(zip(twin.agents, matrix)))
        assert np.array_equal(obs, np.stack(list(twin_obs.values())))


def test_step_array_before_reset_and_after_the_end_is_refused():
    env = chainenv.parallel_env(n_robots=2, max_cycles=1)
    with pytest.raises(RuntimeError, match="reset"):
        env.step_array(np.zeros((2, 6)))
    env.reset_array(seed=0)
    *_, truncated, _ = env.step_array(np.zeros((2, 6)))
    assert truncated and env.agents == []
    with pytest.raises(RuntimeError, match="episode is over"):
        env.step_array(np.zeros((2, 6)))
