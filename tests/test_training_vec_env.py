"""The SB3 VecEnv adapter: one slot per robot, auto-reset, terminal observation, truncation flag, seeding,
attribute forwarding and VecMonitor; and the standard SuperSuit recipe on the unmodified env."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="the training tests need the `train` extra (stable-baselines3)")

from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

import chainenv  # noqa: E402
from chainenv import Scene, make_action  # noqa: E402
from policies.behaviour_wrapper import BehaviourActions  # noqa: E402
from training.vec_env import ParallelVecEnv  # noqa: E402

N, COPIES = 3, 2


def factory(**fields):
    fields = {"n_robots": N, "prey_distance": 0.6, **fields}
    return lambda: chainenv.parallel_env(**fields)


def random_actions(venv, rng):
    return rng.uniform(-1, 1, size=(venv.num_envs, *venv.action_space.shape)).astype(np.float32)


def reference_episode(seed, steps, **fields):
    """Observations of one copy run alone with zero actions: after reset, after each step, after the next reset."""
    env = factory(**fields)()
    obs, _ = env.reset(seed=seed)
    frames = [obs]
    for _ in range(steps):
        obs, *_ = env.step({a: make_action(0, 0, "off") for a in env.agents})
        frames.append(obs)
    frames.append(env.reset()[0])
    return [np.stack([f[a] for a in env.possible_agents]) for f in frames]


def test_one_slot_per_robot_robot_major_and_copy_j_seeded_with_seed_plus_j():
    venv = ParallelVecEnv(factory(), COPIES)
    assert venv.num_envs == COPIES * N
    assert venv.observation_space.shape == (chainenv.parallel_env().layout.size,)
    venv.seed(7)
    obs = venv.reset()
    for j in range(COPIES):
        assert np.array_equal(obs[j * N:(j + 1) * N], reference_episode(7 + j, 0)[0])
    assert venv.seed(7) == [7, 7, 7, 8, 8, 8]


def test_time_limit_end_auto_resets_with_terminal_observation_and_truncation_flag():
    steps = 5
    venv = ParallelVecEnv(factory(max_cycles=steps), COPIES)
    venv.seed(3)
    venv.reset()
    zero = np.tile(make_action(0, 0, "off"), (venv.num_envs, 1))
    for step in range(1, steps + 1):
        obs, _, dones, infos = venv.step(zero)
        assert dones.all() == (step == steps) and dones.any() == (step == steps)
        assert all(info["TimeLimit.truncated"] == (step == steps) for info in infos)
        assert all(("terminal_observation" in info) == (step == steps) for info in infos)
    for j in range(COPIES):
        reference = reference_episode(3 + j, steps, max_cycles=steps)
        terminal = np.stack([infos[j * N + r]["terminal_observation"] for r in range(N)])
        assert np.array_equal(terminal, reference[steps])
        assert np.array_equal(obs[j * N:(j + 1) * N], reference[steps + 1])  # the copy's next episode
    assert not any(info["is_success"] for info in infos)


def test_success_ends_the_episode_without_the_truncation_flag():
    venv = ParallelVecEnv(factory(n_robots=1, success_hold_time=0.12), 1)  # one green robot between nest and prey
    scene = Scene(positions=np.array([[0.3, 0.0]]), headings=np.zeros(1), prey=np.array([0.6, 0.0]),
                  ranges=np.array([[0.8, 0.5, 0.5, 0.5]]))
    venv.set_options({"scene": scene})
    venv.reset()
    green = make_action(0, 0, "green")[None]
    _, _, dones, infos = venv.step(green)
    assert not dones[0]
    _, rewards, dones, infos = venv.step(green)
    assert dones[0] and infos[0]["is_success"] and not infos[0]["TimeLimit.truncated"]
    assert rewards[0] > 0 and "terminal_observation" in infos[0]


def test_same_seed_and_actions_give_identical_observations_across_auto_resets():
    runs = []
    for seed in (11, 11, 12):
        venv = ParallelVecEnv(factory(max_cycles=60), COPIES)
        venv.seed(seed)
        frames = [venv.reset()]
        rng = np.random.default_rng(0)
        for _ in range(200):
            frames.append(venv.step(random_actions(venv, rng))[0])
        runs.append(np.stack(frames))
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_get_set_attr_env_method_and_env_is_wrapped_answer_per_slot():
    venv = ParallelVecEnv(lambda: BehaviourActions(chainenv.parallel_env(n_robots=N, prey_distance=0.6)), COPIES)
    assert venv.get_attr("max_cycles") == [83334] * venv.num_envs
    venv.set_attr("max_cycles", 9, indices=[4])  # slot 4 = robot 1 of copy 1: the whole copy changes
    assert venv.get_attr("max_cycles") == [83334] * N + [9] * N
    assert venv.get_attr("max_cycles", indices=[0, 5]) == [83334, 9]
    assert venv.env_method("action_space", "robot_0", indices=[1, 2]) == [venv.action_space] * 2
    assert venv.env_is_wrapped(BehaviourActions) == [True] * venv.num_envs
    assert venv.env_is_wrapped(VecMonitor, indices=0) == [False]


def test_vec_monitor_reports_every_slots_episode():
    steps = 4
    venv = VecMonitor(ParallelVecEnv(factory(max_cycles=steps, reward="shaped"), COPIES))
    venv.seed(0)
    venv.reset()
    rng = np.random.default_rng(1)
    returns = np.zeros(venv.num_envs)
    for _ in range(steps):
        _, rewards, dones, infos = venv.step(random_actions(venv, rng))
        returns += rewards
    assert dones.all()
    assert [info["episode"]["l"] for info in infos] == [steps] * venv.num_envs
    assert np.allclose([info["episode"]["r"] for info in infos], returns, atol=1e-5)
    assert np.allclose(returns.reshape(COPIES, N), returns.reshape(COPIES, N)[:, :1])  # one team reward


def test_standard_supersuit_recipe_runs_on_the_unmodified_env():
    ss = pytest.importorskip("supersuit", reason="the SuperSuit recipe test needs supersuit")
    env = chainenv.parallel_env(n_robots=N, prey_distance=0.6, max_cycles=100)
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 2, base_class="stable_baselines3")
    venv = VecMonitor(venv)
    assert venv.num_envs == 2 * N
    venv.reset()
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(250):
        obs, _, dones, infos = venv.step(random_actions(venv, rng))
        assert obs.shape == (venv.num_envs, *venv.observation_space.shape)
        if dones.any():
            ends += 1
            assert all("terminal_observation" in info and "episode" in info for info in infos)
    assert ends == 2  # two time-limit ends in 250 steps of 100


def test_sb3s_video_recorder_records_the_copies_side_by_side(tmp_path):
    pytest.importorskip("moviepy", reason="SB3's VecVideoRecorder writes with moviepy (the dev extra)")
    from stable_baselines3.common.vec_env import VecVideoRecorder
    from stable_baselines3.common.vec_env.base_vec_env import tile_images

    venv = ParallelVecEnv(factory(render_mode="rgb_array", max_cycles=50), COPIES)
    venv.reset()
    images = venv.get_images()
    assert len(images) == venv.num_envs and all(i.shape == (600, 600, 3) and i.dtype == np.uint8 for i in images)
    frame = venv.render()
    assert frame.size == COPIES * images[0].size  # one picture per copy, tiled: not one per slot
    assert np.array_equal(frame, tile_images(images[::N]))
    recorder = VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda step: step == 0, video_length=10,
                                name_prefix="chain")
    recorder.reset()
    rng = np.random.default_rng(0)
    for _ in range(12):
        recorder.step(random_actions(venv, rng))
    recorder.close()
    (video,) = tmp_path.glob("chain-step-0-to-step-10.mp4")
    assert video.stat().st_size > 1000


def test_without_rgb_array_copies_render_gives_nothing():
    venv = ParallelVecEnv(factory(), COPIES)
    venv.reset()
    with pytest.warns(UserWarning, match="no `render_mode`"):
        assert venv.render_mode is None and venv.render() is None


@pytest.mark.parametrize("shape", [(N * COPIES,), (N, 6), (N * COPIES + 1, 6), (N * COPIES, 5)])
def test_a_batch_of_the_wrong_shape_names_the_shape(shape):
    venv = ParallelVecEnv(factory(), COPIES)
    venv.reset()
    with pytest.raises(ValueError, match=rf"actions of shape \({shape[0]},.*expected \({N * COPIES}, 6\)"):
        venv.step(np.zeros(shape, dtype=np.float32))
