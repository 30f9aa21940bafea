"""Loading learned policies: behaviour-level models act through the primitives; a model for another observation
layout, a model without its card and a truncated file are refused with clear errors."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="the training tests need the `train` extra (stable-baselines3)")

from stable_baselines3 import PPO  # noqa: E402

import chainenv  # noqa: E402
from evaluation import PolicySpec, make_policy  # noqa: E402
from policies.behaviour_wrapper import BehaviourActions  # noqa: E402
from policies.learned import LearnedPolicy, ModelCard, attach_card  # noqa: E402
from training.vec_env import ParallelVecEnv  # noqa: E402


def saved_model(path, action_level="wheels", card=True, decision_steps=1, **fields):
    """An untrained PPO model for a 2-robot env with `fields`, saved to `path` (with its card unless told)."""
    def make():
        env = chainenv.parallel_env(n_robots=2, prey_distance=0.6, **fields)
        return BehaviourActions(env, decision_steps) if action_level == "behaviours" else env

    venv = ParallelVecEnv(make)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, seed=0, device="cpu")
    if card:
        attach_card(model, ModelCard.for_layout(venv.get_attr("layout", indices=0)[0], action_level,
                                                decision_steps))
    model.save(path)
    return path


def test_behaviour_level_model_acts_with_wheel_and_led_actions_via_a_policy_spec(tmp_path):
    path = saved_model(tmp_path / "b.zip", "behaviours")
    policy = make_policy(PolicySpec("policies.learned.from_file", {"path": str(path)}), seed=0)
    env = chainenv.parallel_env(n_robots=2, prey_distance=0.6)
    observations, _ = env.reset(seed=0)
    policy.reset(env.agents, seed=0)
    actions = policy.act(observations)
    assert policy.card.action_level == "behaviours"
    assert all(a.shape == (6,) and a.dtype == np.float32 for a in actions.values())
    env.step(actions)


def test_a_model_for_another_observation_layout_is_refused_naming_both(tmp_path):
    path = saved_model(tmp_path / "k2.zip", blobs_per_colour=2)
    env = chainenv.parallel_env(n_robots=2, prey_distance=0.6)
    with pytest.raises(ValueError, match=r"blobs_per_colour=2: 51 values.*blobs_per_colour=4: 83 values"):
        LearnedPolicy.load(path, layout=env.layout)
    policy = LearnedPolicy.load(path)
    observations, _ = env.reset(seed=0)
    policy.reset(env.agents)
    with pytest.raises(ValueError, match="83 values, the model was trained for layout"):
        policy.act(observations)


def test_a_truncated_file_and_a_model_without_a_card_are_refused(tmp_path):
    whole = saved_model(tmp_path / "m.zip").read_bytes()
    (tmp_path / "cut.zip").write_bytes(whole[: len(whole) // 2])
    with pytest.raises(ValueError, match="truncated or corrupt"):
        LearnedPolicy.load(tmp_path / "cut.zip")
    with pytest.raises(FileNotFoundError):
        LearnedPolicy.load(tmp_path / "missing.zip")
    with pytest.raises(ValueError, match="no chainenv model card"):
        LearnedPolicy.load(saved_model(tmp_path / "bare.zip", card=False))


def test_a_behaviours_model_with_decision_steps_decides_once_per_k_control_steps(tmp_path):
    policy = LearnedPolicy.load(saved_model(tmp_path / "k4.zip", "behaviours", decision_steps=4))
    assert policy.card.decision_steps == 4
    decisions = []
    predict = policy.model.predict
    policy.model.predict = lambda obs, deterministic: decisions.append(len(obs)) or predict(obs, deterministic)
    env = chainenv.parallel_env(n_robots=2, prey_distance=0.6)
    observations, _ = env.reset(seed=0)
    for episode in range(2):
        policy.reset(env.agents, seed=episode)
        for _ in range(9):
            observations, *_ = env.step(policy.act(observations))
    assert decisions == [2] * 6  # steps 0, 4, 8 of each episode


def test_a_card_refuses_decision_steps_for_the_wheels_level():
    with pytest.raises(ValueError, match="decision_steps"):
        ModelCard("wheels", 15, 4, decision_steps=8)
    with pytest.raises(ValueError, match="decision_steps"):
        ModelCard("behaviours", 15, 4, decision_steps=0)
    with pytest.raises(ValueError, match="chain_flags with action_level 'wheels'"):
        ModelCard("wheels", 15, 4, chain_flags=True)
    with pytest.raises(ValueError, match="chain_flags = 1 must be a bool"):
        ModelCard("behaviours", 15, 4, chain_flags=1)
    assert ModelCard("behaviours", 15, 4, previous_primitive=True, chain_flags=True).input_size == 83 + 5 + 2


def test_a_frame_stacked_model_sees_the_same_stacked_input_as_in_training(tmp_path):
    from stable_baselines3.common.vec_env import VecFrameStack

    def make():
        return chainenv.parallel_env(n_robots=2, prey_distance=0.6)

    venv = VecFrameStack(ParallelVecEnv(make), 3)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, seed=0, device="cpu")
    attach_card(model, ModelCard.for_layout(venv.get_attr("layout", indices=0)[0], "wheels", frame_stack=3))
    model.save(tmp_path / "stack3.zip")
    policy = LearnedPolicy.load(tmp_path / "stack3.zip")
    assert policy.card.frame_stack == 3
    venv.seed(7)
    stacked = venv.reset()
    env = make()
    observations, _ = env.reset(seed=7)
    policy.reset(env.possible_agents)
    for _ in range(6):
        expected, _ = model.predict(stacked, deterministic=True)
        actions = policy.act(observations)
        np.testing.assert_array_equal(np.stack([actions[a] for a in env.possible_agents]), expected)
        stacked, *_ = venv.step(expected)
        observations, *_ = env.step(actions)


def test_a_digest_pins_the_model_file_of_an_evaluation_spec(tmp_path):
    from policies.learned import file_digest

    path = saved_model(tmp_path / "m.zip")
    digest = file_digest(path)[:19]
    assert digest.startswith("sha256-")
    spec = PolicySpec("policies.learned.from_file", {"path": str(path), "digest": digest})
    assert make_policy(spec, seed=0).card.action_level == "wheels"
    saved_model(path, decision_steps=1, blobs_per_colour=2)  # retrained in place: another file, same path
    with pytest.raises(ValueError, match=f"the spec's digest is '{digest}'"):
        make_policy(spec, seed=0)
    for bad in ("sha256-ab", 123456789012, file_digest(path)[7:19]):  # too short, not text, no prefix
        with pytest.raises(ValueError, match="at least 12 hex digits"):
            make_policy(PolicySpec("policies.learned.from_file", {"path": str(path), "digest": bad}), seed=0)
