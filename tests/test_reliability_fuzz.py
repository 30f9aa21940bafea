"""Hostile input: random valid configs under extreme actions keep every invariant (hypothesis); every invalid
config value, action and reset argument is refused with one ValueError that names the culprit."""

from __future__ import annotations

import dataclasses
import os
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import chainenv
from chainenv import ChainEnvConfig, Led, Scene, make_config

OVERLAP_TOLERANCE = 0.005  # metres
EXAMPLES = int(os.environ.get("CHAINENV_FUZZ_EXAMPLES", "50"))  # `make soak` raises it
STEPS = 200
MODE_LENGTH = 25  # steps each action mode is held, so robots press into walls and each other
MODES = ("forward", "backward", "spin", "led_flicker", "random", "huge", "vector")
FUZZ = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# --- valid configs, extreme actions -------------------------------------------------------------------------------


@st.composite
def valid_configs(draw) -> ChainEnvConfig:
    red_min = draw(st.floats(0.1, 1.5))
    led_min = draw(st.floats(0.1, 1.0))
    return make_config(
        n_robots=draw(st.integers(1, 20)),
        prey_distance=draw(st.none() | st.floats(0.25, 3.35)),
        ir_noise=draw(st.floats(0.0, 0.5)),
        ir_range=draw(st.floats(0.01, 0.5)),
        camera_distance_noise=draw(st.floats(0.0, 0.05)),  # 10 x the paper's; larger: see the test below
        camera_bearing_noise=draw(st.floats(0.0, math.pi)),
        red_range_min=red_min, red_range_max=red_min + draw(st.floats(0.0, 1.0)),
        led_range_min=led_min, led_range_max=led_min + draw(st.floats(0.0, 1.0)),
        blobs_per_colour=draw(st.integers(1, 6)),
        reward=draw(st.sampled_from(("sparse", "shaped"))),
    )  # physics (speed, sizes, masses) stays the paper's: the 5 mm tolerance is for that model


# one fixed action vector of any finite floats (subnormals, 1e308, -0.0 ...): wheels clip, the LED is the argmax
vectors = st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=6, max_size=6)


def actions_for(mode: str, step: int, agents: list[str], rng: np.random.Generator,
                vector: list[float]) -> dict[str, np.ndarray]:
    n = len(agents)
    leds = np.zeros((n, 4))
    leds[:, step % 4] = 1.0  # a new LED every step in every mode; 'led_flicker' also flickers per robot
    wheels = {"forward": np.ones((n, 2)), "backward": -np.ones((n, 2)),
              "spin": np.tile([1.0, -1.0], (n, 1)), "led_flicker": np.zeros((n, 2)),
              "random": rng.uniform(-1, 1, (n, 2)), "huge": rng.choice([-1e6, 1e6, -1e30, 1e30], (n, 2))}
    if mode == "vector":
        matrix = np.tile(np.asarray(vector, dtype=np.float64), (n, 1))
    else:
        if mode == "led_flicker":
            leds = rng.uniform(-1e6, 1e6, (n, 4))
        matrix = np.hstack([wheels[mode], leds])
    dtype = np.float32 if step % 2 else np.float64  # both dtypes a learner might send
    return {a: matrix[i].astype(dtype) if mode != "vector" else matrix[i] for i, a in enumerate(agents)}


def check_invariants(env: chainenv.ChainEnv, observations: dict, rewards: dict) -> None:
    state = env.world_state
    c = state.config
    r = c.robot_radius
    assert np.all(np.isfinite(state.positions)) and np.all(np.isfinite(state.headings))
    assert np.all(np.abs(state.positions) <= c.half_size - r + OVERLAP_TOLERANCE), "robot outside the arena"
    if state.n_robots > 1:
        pair = np.linalg.norm(state.positions[:, None] - state.positions[None], axis=2)
        np.fill_diagonal(pair, np.inf)
        assert pair.min() >= 2 * r - OVERLAP_TOLERANCE, f"robots overlap by {2 * r - pair.min():.4f} m"
    assert np.linalg.norm(state.positions, axis=1).min() >= r + c.nest_radius - OVERLAP_TOLERANCE, "robot in nest"
    if state.prey is not None:
        gap = np.linalg.norm(state.positions - state.prey, axis=1).min()
        assert gap >= r + c.prey_radius - OVERLAP_TOLERANCE, "robot inside the prey"
    assert set(observations) == set(env.possible_agents)
    for agent, obs in observations.items():
        assert obs.dtype == np.float32 and np.all(np.isfinite(obs)), agent
        assert env.observation_space(agent).contains(obs), agent
    assert all(math.isfinite(v) for v in rewards.values())
    assert list(state.leds) == [int(x) for x in state.leds] and np.all((state.leds >= 0) & (state.leds < len(Led)))


@FUZZ
@given(config=valid_configs(), seed=st.integers(0, 2**32 - 1),
       modes=st.lists(st.sampled_from(MODES), min_size=STEPS // MODE_LENGTH, max_size=STEPS // MODE_LENGTH),
       vector=vectors)
def test_random_valid_configs_under_extreme_actions_keep_every_invariant(config, seed, modes, vector):
    env = chainenv.parallel_env(config)
    observations, _ = env.reset(seed=seed)
    check_invariants(env, observations, {})
    rng = np.random.default_rng(seed)
    for step in range(STEPS):
        if not env.agents:  # a success ends the episode; carry on in a new one
            observations, _ = env.reset()
        actions = actions_for(modes[step // MODE_LENGTH], step, env.agents, rng, vector)
        observations, rewards, terminations, truncations, infos = env.step(actions)
        check_invariants(env, observations, rewards)
        assert set(terminations) == set(truncations) == set(infos) == set(env.possible_agents)


@FUZZ
@given(config=valid_configs(), seed=st.integers(0, 2**32 - 1))
def test_valid_config_gives_identical_episodes_from_one_seed(config, seed):
    def episode():
        env = chainenv.parallel_env(config)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        trace = [np.stack(list(obs.values()))]
        for step in range(20):
            obs, *_ = env.step(actions_for("random", step, env.agents, rng, []))
            trace.append(np.stack(list(obs.values())))
        return np.stack(trace), env.world_state.positions
    (a, pa), (b, pb) = episode(), episode()
    assert np.array_equal(a, b) and np.array_equal(pa, pb)


def test_large_distance_noise_keeps_observations_inside_their_space():
    config = make_config(n_robots=3, prey_distance=None, ir_noise=0.0, red_range_min=0.5, red_range_max=0.5,
                         led_range_min=0.5, led_range_max=0.5, blobs_per_colour=1, camera_distance_noise=0.125,
                         camera_bearing_noise=0.0)
    env = chainenv.parallel_env(config)
    observations, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for step in range(200):
        observations, rewards, *_ = env.step(actions_for("forward", step, env.agents, rng, []))
        check_invariants(env, observations, rewards)


# --- invalid configs ------------------------------------------------------------------------------------------------

FIELDS = [f.name for f in dataclasses.fields(ChainEnvConfig)]
BAD_VALUES = {"str": "x", "None": None, "bool": True, "nan": float("nan"), "inf": float("inf"),
              "-inf": float("-inf"), "negative": -1, "list": [1], "complex": 1j}


@pytest.mark.parametrize("kind", BAD_VALUES)
@pytest.mark.parametrize("name", FIELDS)
def test_every_invalid_field_value_is_one_value_error_naming_the_field(name, kind):
    value = BAD_VALUES[kind]
    if (name, kind) in {("prey_distance", "None")}:
        pytest.skip("None is valid here: no prey")
    if name == "reward" and kind == "str":
        value = "dense"
    with pytest.raises(ValueError) as error:
        chainenv.parallel_env(**{name: value})
    assert repr(name) in str(error.value), str(error.value)


# type-valid but absurd values: refused naming the field, or an env that resets, steps and stays finite
EXTREMES = [0, 10**6, 10**20, 10**400, 1e-300, 1e300, 5e-324]


@pytest.mark.parametrize("value", EXTREMES, ids=str)
@pytest.mark.parametrize("name", [f for f in FIELDS if f != "reward"])
def test_extreme_values_are_refused_by_name_or_work(name, value):
    try:
        config = make_config(n_robots=3, **{name: value}) if name != "n_robots" else make_config(n_robots=value)
    except ValueError as error:
        assert name in str(error), str(error)  # the culprit is named, in quotes or in the explanation
        return
    with np.errstate(over="ignore"):  # observation bounds of 1e300 ranges are inf in float32, by design
        env = chainenv.parallel_env(config.replace(max_cycles=min(config.max_cycles, 10**6)))
        observations, _ = env.reset(seed=0)
        for _ in range(3):
            observations, rewards, *_ = env.step({a: np.ones(6) for a in env.agents})
        check_invariants(env, observations, rewards)


def test_unknown_field_and_non_config_are_refused():
    with pytest.raises(ValueError, match="'n_robot'.*did you mean 'n_robots'"):
        make_config(n_robot=3)
    with pytest.raises(ValueError, match="'robot_diameter'.*robot_mass = 5e-324"):
        make_config(robot_mass=5e-324)  # moment of inertia underflows to 0: pymunk would assert deep inside
    with pytest.raises(ValueError, match="'max_speed' = 1000000.0 .* collisions would be missed"):
        make_config(max_speed=10**6)  # robots would tunnel through walls and each other
    with pytest.raises(ValueError, match="'control_dt' = 5e-324 / physics_substeps"):
        make_config(control_dt=5e-324)
    with pytest.raises(ValueError, match="'ir_count' = 100000 must be <= 1000"):
        make_config(ir_count=100_000)


def test_int_for_a_float_field_is_stored_as_float():
    config = make_config(prey_distance=2, ir_range=10**20)
    assert type(config.prey_distance) is float and type(config.ir_range) is float
    assert config == make_config(prey_distance=2.0, ir_range=1e20)


# --- invalid actions and reset arguments ----------------------------------------------------------------------------

@pytest.fixture
def env():
    env = chainenv.parallel_env(n_robots=3)
    env.reset(seed=0)
    return env


def still(env):
    return {a: np.zeros(6) for a in env.agents}


BAD_ACTIONS = {  # beyond tests/test_env_api.py: NaN/inf in one slot, other dtypes, ragged and nested values
    "nan_in_led": (np.array([0, 0, 0, np.nan, 0, 0]), "robot_1 is not finite"),
    "-inf_float32": (np.array([0, -np.inf, 0, 0, 0, 0], np.float32), "robot_1 is not finite"),
    "complex": (np.zeros(6, complex), "robot_1 is not numeric"),
    "bytes": (b"\x00" * 6, "robot_1 is not numeric"),
    "object_array": (np.array([object()] * 6), "robot_1 is not numeric"),
    "dict": ({"left": 1.0}, "robot_1 is not numeric"),
    "ragged": ([0, [1, 2], 3, 4, 5, 6], "robot_1 is not an array of 6 numbers"),
    "huge_python_int": ([10**30] * 6, "robot_1 is not numeric"),
    "datetime": (np.array(["2020-01-01"] * 6, dtype="datetime64[D]"), "robot_1 is not numeric"),
    "empty": (np.zeros(0), "robot_1 has shape (0,)"),
    "scalar": (1.0, "robot_1 has shape ()"),
    "column": (np.zeros((6, 1)), "robot_1 has shape (6, 1)"),
    "seven": (np.zeros(7), "robot_1 has shape (7,)"),
}


@pytest.mark.parametrize("case", BAD_ACTIONS)
def test_bad_action_is_one_value_error_naming_the_agent(env, case):
    bad, words = BAD_ACTIONS[case]
    before = env.world_state
    actions = still(env)
    actions["robot_1"] = bad
    with pytest.raises(ValueError) as error:
        env.step(actions)
    assert words in str(error.value)
    assert env.world_state.time == before.time  # refused before anything moved


@pytest.mark.parametrize("actions, words", [
    ([np.zeros(6)] * 3, "must be a dict"), (None, "must be a dict"), (np.zeros((3, 6)), "must be a dict"),
    ({}, "no action for agent(s) ['robot_0', 'robot_1', 'robot_2']"),
    ({0: np.zeros(6), 1: np.zeros(6), 2: np.zeros(6)}, "unknown agent(s) [0, 1, 2]"),
])
def test_bad_action_dict_is_refused(env, actions, words):
    with pytest.raises(ValueError) as error:
        env.step(actions)
    assert words in str(error.value)


def test_extreme_but_finite_actions_are_clipped_not_refused(env):
    for value in (1e308, -1e308, 5e-324, np.finfo(np.float32).max):
        observations, rewards, *_ = env.step({a: np.full(6, value) for a in env.agents})
        check_invariants(env, observations, rewards)
    for action in (np.ones(6, dtype=np.int8), np.ones(6, dtype=bool), [1, 1, 0, 0, 0, 0], np.ones(6, np.float16)):
        observations, rewards, *_ = env.step({a: action for a in env.agents})
        check_invariants(env, observations, rewards)


@pytest.mark.parametrize("seed", [-1, 1.5, "0", True, float("nan"), [1, 2]], ids=repr)
def test_bad_reset_seed_is_refused(seed):
    with pytest.raises(ValueError, match="reset seed must be a non-negative int"):
        chainenv.parallel_env(n_robots=2).reset(seed=seed)


def test_bad_reset_options_are_refused():
    env = chainenv.parallel_env(n_robots=2)
    env.reset(seed=np.int64(3))  # numpy ints are ints
    with pytest.raises(ValueError, match="options must be a dict"):
        env.reset(options="scene")
    with pytest.raises(ValueError, match=r"options\['scene'\] must be a chainenv.Scene"):
        env.reset(options={"scene": np.zeros((2, 2))})
    with pytest.raises(ValueError, match="scene headings"):
        env.reset(options={"scene": Scene(np.zeros((2, 2)), np.full(2, np.nan))})
