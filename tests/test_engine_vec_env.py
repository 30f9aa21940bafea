"""The engine VecEnv (`training.engine_vec_env.EngineVecEnv`): SB3's VecEnv contract with `ParallelVecEnv`'s
conventions at both action levels (spaces, auto-reset with terminal observation, truncation flag, success, seeding,
slots independent of their batch), the PettingZoo env's observations, rewards and infos where the engine is exact
(contact-free motion, noise off), bad input refused by name, and real PPO on it."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="the training tests need the `train` extra (stable-baselines3)")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

import chainenv  # noqa: E402
from chainenv import Scene, make_action  # noqa: E402
from chainenv.env import ChainEnv  # noqa: E402
from policies.behaviour_wrapper import BehaviourActions, Primitive  # noqa: E402
from policies.learned import LearnedPolicy  # noqa: E402
from training import train_ppo  # noqa: E402
from training.engine_vec_env import EngineVecEnv  # noqa: E402
from training.vec_env import ParallelVecEnv  # noqa: E402

N, ENVS = 3, 2
LEVELS = [("wheels", 1), ("behaviours", 3)]
NO_NOISE = dict(ir_noise=0.0, camera_distance_noise=0.0, camera_bearing_noise=0.0)
ENV_INFO_KEYS = {"time", "path", "path_robots", "path_since", "first_path_time", "completion_time"}


def config(**fields):
    return chainenv.make_config(**{"n_robots": N, "prey_distance": 0.6, **fields})


def engine(level="wheels", decision_steps=1, envs=ENVS, **fields):
    return EngineVecEnv([config(**fields)] * envs, level, decision_steps)


def env_path(level="wheels", decision_steps=1, copies=ENVS, **fields):
    """The same envs on the env path: ParallelVecEnv over PettingZoo copies (behaviours: BehaviourActions)."""
    def make():
        env = ChainEnv(config(**fields))
        return BehaviourActions(env, decision_steps) if level == "behaviours" else env
    return ParallelVecEnv(make, copies)


def random_actions(venv, rng):
    if venv.action_space.shape == ():
        return rng.integers(0, len(Primitive), venv.num_envs)
    return rng.uniform(-1, 1, (venv.num_envs, 6)).astype(np.float32)


def run(venv, seed, steps, actions_seed=0):
    """Observations, rewards and dones of `steps` steps with random actions after `seed(seed)` and `reset()`."""
    venv.seed(seed)
    frames, rewards, dones = [venv.reset()], [], []
    rng = np.random.default_rng(actions_seed)
    for _ in range(steps):
        obs, reward, done, _ = venv.step(random_actions(venv, rng))
        frames.append(obs)
        rewards.append(reward)
        dones.append(done)
    return np.stack(frames), np.stack(rewards), np.stack(dones)


@pytest.mark.parametrize("level, decision_steps", LEVELS)
def test_spaces_shapes_dtypes_and_infos_are_the_env_paths(level, decision_steps):
    venv = engine(level, decision_steps)
    reference = env_path(level, decision_steps)
    assert venv.num_envs == reference.num_envs == ENVS * N
    assert venv.observation_space == reference.observation_space
    assert venv.action_space == reference.action_space
    assert venv.get_attr("layout", indices=0) == [ChainEnv(config()).layout]
    obs = venv.reset()
    assert obs.shape == (ENVS * N, venv.observation_space.shape[0]) and obs.dtype == np.float32
    assert all(venv.observation_space.contains(o) for o in obs)
    assert all(set(info) == ENV_INFO_KEYS for info in venv.reset_infos)
    obs, rewards, dones, infos = venv.step(random_actions(venv, np.random.default_rng(0)))
    assert obs.shape == (ENVS * N, venv.observation_space.shape[0]) and obs.dtype == np.float32
    assert rewards.shape == dones.shape == (ENVS * N,) and rewards.dtype == np.float32 and dones.dtype == bool
    assert len(infos) == ENVS * N and all(set(info) == ENV_INFO_KEYS | {"TimeLimit.truncated"} for info in infos)
    assert infos[0]["time"] == pytest.approx(0.12 * decision_steps)
    assert infos[0]["path_robots"].shape == (N,) and infos[0]["path_robots"].dtype == np.int64


def test_env_j_is_laid_out_as_chainenv_reset_with_seed_plus_j_and_later_episodes_continue_its_stream():
    steps = 4
    venv = engine(max_cycles=steps)
    assert venv.seed(7) == [7, 7, 7, 8, 8, 8]
    venv.reset()
    references = [ChainEnv(config()) for _ in range(ENVS)]
    for episode in range(2):
        for j, env in enumerate(references):
            env.reset(seed=7 + j if episode == 0 else None)
            state = env.world_state
            for name in ("positions", "headings", "ranges", "prey"):
                np.testing.assert_array_equal(venv.batch.world.field(name)[j], getattr(state, name), err_msg=name)
        for _ in range(steps):
            venv.step(np.zeros((venv.num_envs, 6), dtype=np.float32))


@pytest.mark.parametrize("level, decision_steps", LEVELS)
def test_a_time_limit_end_auto_resets_with_terminal_observation_and_truncation_flag(level, decision_steps):
    steps = 3
    venv = engine(level, decision_steps, max_cycles=steps * decision_steps)
    longer = engine(level, decision_steps, max_cycles=steps * decision_steps + 1)  # the same run, one step on
    for v in (venv, longer):
        v.seed(3)
        v.reset()
    rng = np.random.default_rng(0)
    for step in range(1, steps + 1):
        actions = random_actions(venv, rng)
        _, _, dones, infos = venv.step(actions)
        unended, *_ = longer.step(actions)
        assert dones.all() == (step == steps) and dones.any() == (step == steps)
        assert all(info["TimeLimit.truncated"] == (step == steps) for info in infos)
        assert all(("terminal_observation" in info) == (step == steps) for info in infos)
    np.testing.assert_array_equal(np.stack([info["terminal_observation"] for info in infos]), unended)
    assert not any(info["is_success"] for info in infos)
    world, unended_world = venv.batch.world.field, longer.batch.world.field
    assert (world("steps") == 0).all() and all(info["time"] == 0.0 for info in venv.reset_infos)  # a new episode
    assert not np.array_equal(world("positions"), unended_world("positions"))


SCENE = Scene(positions=np.array([[0.3, 0.0]]), headings=np.zeros(1), prey=np.array([0.6, 0.0]),
              ranges=np.array([[0.8, 0.5, 0.5, 0.5]]))  # one robot between nest and prey


@pytest.mark.parametrize("level, action", [("wheels", make_action(0, 0, "green")), ("behaviours", Primitive.HOLD)])
def test_success_ends_the_episode_with_is_success_and_the_env_paths_reward(level, action):
    """A robot showing green between nest and prey (HOLD behind the nest shows green) is a path; with a hold time
    of one step the second step succeeds, as on the env path, with the same rewards."""
    fields = dict(n_robots=1, success_hold_time=0.12, reward="shaped", **NO_NOISE)  # the same motion
    results = []
    for venv in (engine(level, 1, envs=1, **fields), env_path(level, 1, copies=1, **fields)):
        venv.set_options({"scene": SCENE})
        venv.reset()
        results.append([venv.step(np.array([action])) for _ in range(2)])
    for (_, rewards, dones, infos), (_, env_rewards, env_dones, env_infos) in zip(*results):
        np.testing.assert_array_equal(rewards, env_rewards)
        np.testing.assert_array_equal(dones, env_dones)
        assert infos[0]["path"] == env_infos[0]["path"]
    _, rewards, dones, infos = results[0][1]
    assert dones[0] and infos[0]["is_success"] and not infos[0]["TimeLimit.truncated"]
    assert rewards[0] > 0 and infos[0]["completion_time"] == pytest.approx(0.12)


@pytest.mark.parametrize("level, decision_steps", LEVELS)
def test_same_seed_same_run_across_auto_resets(level, decision_steps):
    runs = [run(engine(level, decision_steps, max_cycles=30), seed, 40) for seed in (11, 11, 12)]
    for a, b in zip(runs[0], runs[1]):
        np.testing.assert_array_equal(a, b)
    assert runs[0][2].any()  # episodes ended and restarted on the way
    assert not np.array_equal(runs[0][0], runs[2][0])


@pytest.mark.parametrize("level, decision_steps", LEVELS)
def test_an_envs_run_does_not_depend_on_its_batch(level, decision_steps):
    """Env 1 of three (seed 5 + 1) gives the same bits as one env seeded 6 with the same actions, whatever its
    neighbours do, across auto-resets."""
    crowded, alone = engine(level, decision_steps, envs=3, max_cycles=25), engine(level, decision_steps, envs=1,
                                                                                  max_cycles=25)
    crowded.seed(5)
    alone.seed(6)
    frames = [(crowded.reset()[N:2 * N], alone.reset())]
    rng = np.random.default_rng(1)
    for _ in range(40):
        actions = random_actions(crowded, rng)
        frames.append((crowded.step(actions)[0][N:2 * N], alone.step(actions[N:2 * N])[0]))
    for in_batch, by_itself in frames:
        np.testing.assert_array_equal(in_batch, by_itself)


CHAIN = Scene(positions=np.array([[0.3, 0.0], [0.6, 0.0], [0.9, 0.0]]), headings=np.full(3, np.pi / 2),
              prey=np.array([1.2, 0.0]), ranges=np.tile([0.8, 0.5, 0.5, 0.5], (3, 1)))
"""Three robots in a line from the nest to a prey at 1.2 m, 0.3 m apart, facing up: no contact for a while."""


@pytest.mark.parametrize("level, decision_steps", LEVELS)
def test_first_steps_are_the_pettingzoo_envs_where_the_engine_is_exact(level, decision_steps):
    """Noise off and no contacts: observations, rewards, dones and infos as on the env path (pymunk), to rounding
    (the engine's arctan2 and IR rays round differently); positions to 1e-9 m."""
    fields = dict(prey_distance=1.2, reward="shaped", success_hold_time=3.0, **NO_NOISE)
    venv, reference = engine(level, decision_steps, envs=1, **fields), env_path(level, decision_steps, copies=1,
                                                                                **fields)
    for v in (venv, reference):
        v.seed(0)  # the next episode is laid out from the continued seeded stream: the same on both
        v.set_options({"scene": CHAIN})
    np.testing.assert_allclose(venv.reset(), reference.reset(), atol=1e-6)
    rng = np.random.default_rng(2)
    leds = np.array([make_action(0, 0, led) for led in ("green", "yellow", "blue")])
    rewards = []
    for step in range(30 // decision_steps):
        if level == "wheels":  # slow random wheels, the LEDs of a chain
            actions = leds.copy()
            actions[:, :2] = rng.uniform(-0.3, 0.3, (N, 2))
        else:  # holding (a chain) or search walks upwards; orbits and turns would use the streams' draws
            actions = rng.choice([Primitive.HOLD, Primitive.HOLD, Primitive.SEARCH], N)
        obs, reward, done, infos = venv.step(actions)
        env_obs, env_reward, env_done, env_infos = reference.step(actions)
        np.testing.assert_allclose(obs, env_obs, atol=1e-6, err_msg=f"step {step}")
        np.testing.assert_allclose(reward, env_reward, rtol=1e-6, atol=1e-9)
        np.testing.assert_array_equal(done, env_done)
        for key in ("time", "path", "path_since", "first_path_time", "completion_time"):
            assert infos[0][key] == pytest.approx(env_infos[0][key], abs=1e-9), key
        np.testing.assert_array_equal(infos[0]["path_robots"], env_infos[0]["path_robots"])
        positions = reference.copies[0].unwrapped.world_state.positions
        assert np.abs(venv.batch.world.field("positions")[0] - positions).max() < 1e-9
        rewards.append(reward[0])
        if done.any():
            break
    assert len(set(rewards)) > 1  # the path and the shaping term changed the reward on the way


def test_max_cycles_is_read_and_set_per_env():
    venv = engine()
    venv.reset()
    assert venv.get_attr("max_cycles") == [83334] * venv.num_envs
    venv.set_attr("max_cycles", 2, indices=[4])  # slot 4 = robot 1 of env 1: the whole env changes
    assert venv.get_attr("max_cycles") == [83334] * N + [2] * N
    assert venv.get_attr("config", indices=[5])[0].max_cycles == 2
    zero = np.zeros((venv.num_envs, 6), dtype=np.float32)
    venv.step(zero)
    _, _, dones, _ = venv.step(zero)
    assert dones.tolist() == [False] * N + [True] * N
    assert not venv.has_attr("no_such_attribute") and venv.env_is_wrapped(VecMonitor) == [False] * venv.num_envs


@pytest.mark.parametrize("make, actions, match", [
    (lambda: engine(), np.zeros((ENVS * N, 5)), r"actions of shape \(6, 5\).*expected \(6, 6\)"),
    (lambda: engine(), np.zeros((N, 6)), r"actions of shape \(3, 6\).*expected \(6, 6\)"),
    (lambda: engine(), np.where(np.arange(36).reshape(6, 6) == 25, np.nan, 0.0),
     r"action of robot_1 in env 1 \(slot 4\) is not finite"),
    (lambda: engine("behaviours", 2), np.array([0, 1, 7, 0, 0, 0]),
     r"robot_2 in env 0 \(slot 2\) is 7, not a primitive"),
    (lambda: engine("behaviours", 2), np.array([0, 1, 2, 0, 1.5, 0]), r"action of robot_1 in env 1 \(slot 4\) is 1.5"),
    (lambda: engine("behaviours", 2), np.zeros((ENVS * N, 1), dtype=np.int64), r"actions of shape \(6, 1\)"),
])
def test_bad_actions_are_refused_naming_the_slot(make, actions, match):
    venv = make()
    venv.reset()
    with pytest.raises(ValueError, match=match):
        venv.step(actions)


@pytest.mark.parametrize("build, match", [
    (lambda: EngineVecEnv([config(), config(n_robots=4)]), r"configs\[1\] has n_robots = 4, configs\[0\] has 3"),
    (lambda: EngineVecEnv([config(), config(ir_count=8)]), r"configs\[1\] has ir_count = 8"),
    (lambda: EngineVecEnv([]), "configs is empty"),
    (lambda: engine("legs"), "action_level 'legs'"),
    (lambda: engine("wheels", 4), "decision_steps = 4 needs action_level 'behaviours'"),
    (lambda: engine("behaviours", 0), "decision_steps = 0 must be a positive int"),
    (lambda: engine().set_attr("reward", "shaped"), r"set_attr\('reward'\)"),
    (lambda: engine().env_method("render"), r"env_method\('render'\)"),
])
def test_bad_construction_and_calls_are_refused_by_name(build, match):
    with pytest.raises(ValueError, match=match):
        build()


@pytest.mark.parametrize("level, decision_steps", LEVELS)
def test_a_step_before_reset_is_refused(level, decision_steps):
    venv = engine(level, decision_steps)
    with pytest.raises(RuntimeError, match="env 0 was never reset"):
        venv.step(random_actions(venv, np.random.default_rng(0)))


def test_envs_of_several_prey_distances_share_one_batch():
    venv = EngineVecEnv([config(prey_distance=0.6), config(prey_distance=1.8)])
    venv.seed(0)
    venv.reset()
    assert [np.hypot(*p) for p in venv.batch.world.field("prey")] == pytest.approx([0.6, 1.8])


@pytest.mark.parametrize("level, decision_steps", LEVELS)
def test_ppo_learns_on_the_engine_reproducibly(level, decision_steps):
    """Real PPO under VecMonitor: episodes end and are reported, and the same seed learns the same parameters."""
    learned = []
    for _ in range(2):
        venv = VecMonitor(engine(level, decision_steps, max_cycles=12, reward="shaped"))
        model = PPO("MlpPolicy", venv, n_steps=16, batch_size=48, n_epochs=2, seed=4, device="cpu")
        model.learn(2 * 16 * venv.num_envs)
        assert model.num_timesteps == 2 * 16 * venv.num_envs and len(model.ep_info_buffer) > 0
        learned.append(np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()]))
    np.testing.assert_array_equal(*learned)


def test_train_ppo_trains_on_the_compiled_engine(tmp_path):
    out = tmp_path / "run"
    assert train_ppo.main(["--robots", "3", "--distance", "0.6", "--copies", "2", "--n-steps", "32",
                           "--batch-size", "64", "--n-epochs", "1", "--episode-time", "6", "--total-steps", "400",
                           "--action-level", "behaviours", "--decision-steps", "2", "--frame-stack", "2",
                           "--engine", "compiled", "--no-progress", "--out", str(out)]) == 0
    assert LearnedPolicy.load(out / "model.zip").card.frame_stack == 2
    assert '"engine": "compiled"' in (out / "train_config.json").read_text()
