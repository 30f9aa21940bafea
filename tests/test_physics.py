"""Physics invariants under random actions: robots stay in the arena and never interpenetrate."""

import numpy as np
import pytest

import chainenv
from chainenv import Scene, make_action

OVERLAP_TOLERANCE = 0.005  # metres


def check_invariants(env, obs):
    state = env.world_state
    c = state.config
    r = c.robot_radius
    assert np.all(np.abs(state.positions) <= c.half_size - r + OVERLAP_TOLERANCE), "robot outside the arena"
    pair = np.linalg.norm(state.positions[:, None] - state.positions[None], axis=2)
    np.fill_diagonal(pair, np.inf)
    assert pair.min() >= 2 * r - OVERLAP_TOLERANCE, f"robots overlap by {2 * r - pair.min():.4f} m"
    assert np.linalg.norm(state.positions, axis=1).min() >= r + c.nest_radius - OVERLAP_TOLERANCE
    if state.prey is not None:
        assert np.linalg.norm(state.positions - state.prey, axis=1).min() >= r + c.prey_radius - OVERLAP_TOLERANCE
    for agent, o in obs.items():
        assert np.all(np.isfinite(o)) and env.observation_space(agent).contains(o), agent


def test_invariants_hold_for_10000_random_steps_at_n20():
    env = chainenv.parallel_env(n_robots=20, prey_distance=1.2)
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(0)
    steps = 0
    while steps < 10_000:
        # hold each random command for a while so that robots build up contacts with walls and each other
        actions = {a: rng.uniform(-1.2, 1.2, 6) for a in env.agents}
        for _ in range(25):
            obs, rewards, term, trunc, _ = env.step(actions)
            steps += 1
            assert all(np.isfinite(list(rewards.values())))
            if not env.agents:
                obs, _ = env.reset()
        check_invariants(env, obs)


def test_crowd_pushing_into_the_nest_does_not_interpenetrate():
    angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    positions = np.stack([0.5 * np.cos(angles), 0.5 * np.sin(angles)], axis=1)
    env = chainenv.parallel_env(n_robots=16, prey_distance=None)
    obs, _ = env.reset(seed=0, options={"scene": Scene(positions=positions, headings=angles + np.pi)})
    for step in range(1, 301):  # 36 s of full speed ahead: into the nest, then sliding round it to the walls
        obs, *_ = env.step({a: make_action(1.0, 1.0, "off") for a in env.agents})
        if step == 20:
            assert np.linalg.norm(env.world_state.positions, axis=1).max() < 0.4  # jammed round the nest
        check_invariants(env, obs)


@pytest.mark.parametrize("left, right, forward, spin", [(1, 1, 0.2, 0.0), (-1, 1, 0.0, 4.0), (0.5, 0.5, 0.1, 0.0)])
def test_differential_drive_speeds(left, right, forward, spin):
    env = chainenv.parallel_env(n_robots=1, prey_distance=None)
    env.reset(seed=0, options={"scene": Scene(positions=np.array([[-1.0, -1.0]]), headings=np.array([0.0]))})
    steps = 5
    for _ in range(steps):
        env.step({"robot_0": make_action(left, right, "off")})
    state = env.world_state
    t = steps * 0.12
    assert state.positions[0, 0] - (-1.0) == pytest.approx(forward * t, abs=0.01)
    assert state.headings[0] == pytest.approx(spin * t, abs=0.05)
