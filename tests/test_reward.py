"""The team reward: exact values on a hand-placed path, the success bonus, and the shaping term."""

import numpy as np
import pytest

import chainenv
from chainenv import Scene, make_action

HOLD = 1.2  # seconds (10 steps) instead of 100 s, so the test reaches success quickly


def one_robot_at_the_prey(reward="sparse"):
    env = chainenv.parallel_env(n_robots=1, prey_distance=0.6, reward=reward, success_hold_time=HOLD)
    scene = Scene(positions=np.array([[0.3, 0.0]]), headings=np.array([0.0]), prey=np.array([0.6, 0.0]),
                  ranges=np.array([[0.8, 0.5, 0.5, 0.5]]))
    env.reset(seed=0, options={"scene": scene})
    return env


def test_sparse_reward_pays_per_path_step_and_a_bonus_at_success():
    env = one_robot_at_the_prey()
    rewards, done = [], False
    while not done:
        _, r, term, trunc, infos = env.step({"robot_0": make_action(0, 0, "green")})
        rewards.append(r["robot_0"])
        done = term["robot_0"] or trunc["robot_0"]
    assert term["robot_0"] and not trunc["robot_0"]
    assert len(rewards) == 11  # the path appears at step 1 (t = 0.12 s) and has held 1.2 s at step 11
    assert rewards[:-1] == pytest.approx([0.01] * 10)
    assert rewards[-1] == pytest.approx(10.01)
    assert infos["robot_0"]["completion_time"] == pytest.approx(0.12)
    assert env.agents == []


def test_no_path_no_reward():
    env = one_robot_at_the_prey()
    for _ in range(5):
        _, r, *_ = env.step({"robot_0": make_action(0, 0, "yellow")})  # wrong colour: no path
        assert r["robot_0"] == 0.0


def test_shaping_is_potential_based():
    env = one_robot_at_the_prey("shaped")
    _, r, *_ = env.step({"robot_0": make_action(0, 0, "green")})
    # phi goes from 0 (only the nest, 0.6 m from the prey) to 1 - 0.3 / 0.6 = 0.5 (robot 0 joins the chain)
    assert r["robot_0"] == pytest.approx(0.01 + 0.99 * 0.5 - 0.0)
    _, r, *_ = env.step({"robot_0": make_action(0, 0, "green")})
    assert r["robot_0"] == pytest.approx(0.01 + 0.99 * 0.5 - 0.5)
    _, r, *_ = env.step({"robot_0": make_action(0, 0, "off")})
    assert r["robot_0"] == pytest.approx(0.99 * 0.0 - 0.5)


def test_every_robot_gets_the_same_reward():
    env = chainenv.parallel_env(n_robots=4, reward="shaped")
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(50):
        _, r, *_ = env.step({a: rng.uniform(-1, 1, 6) for a in env.agents})
        assert len(set(r.values())) == 1
