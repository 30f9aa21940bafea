"""The models shipped in models/ load as policies and drive a fresh env (issue 5: one per action level and setup)."""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="loading models needs the `train` extra (stable-baselines3)")

import chainenv  # noqa: E402
from evaluation import PolicySpec, Setup, run_trial  # noqa: E402
from policies.learned import LearnedPolicy  # noqa: E402

MODELS = Path(__file__).parent.parent / "models"
EXPECTED = [(level, d) for level in ("wheels", "behaviours") for d in (0.6, 1.2, 1.8)]


@pytest.mark.parametrize("level, distance", EXPECTED)
def test_the_expected_ppo_models_are_shipped(level, distance):
    path = MODELS / f"ppo_{level}_10x{distance}.zip"
    assert path.is_file(), f"{path} is missing"
    assert LearnedPolicy.load(path).card.action_level == level


@pytest.mark.parametrize("path", sorted(MODELS.glob("*.zip")) + sorted(MODELS.glob("experiments/*.zip")),
                         ids=lambda p: p.relative_to(MODELS).as_posix())
def test_every_shipped_model_loads_and_acts_on_a_fresh_env(path):
    """Every model in models/ and models/experiments/ (the replicates and fine-tunes docs/learning.md reports)."""
    assert path.stat().st_size < 3_000_000
    env = chainenv.parallel_env(n_robots=10, prey_distance=_trained_distance(path))
    policy = LearnedPolicy.load(path, layout=env.layout)
    observations, _ = env.reset(seed=123)
    policy.reset(env.possible_agents, seed=123)
    start = env.world_state.positions.copy()
    for _ in range(50):
        actions = policy.act(observations)
        assert set(actions) == set(env.possible_agents)
        assert all(a.shape == (6,) and a.dtype == np.float32 and np.isfinite(a).all() for a in actions.values())
        observations, *_ = env.step(actions)
    assert np.abs(env.world_state.positions - start).max() > 0.01  # the robots moved


def _trained_distance(path: Path) -> float:
    """D of a model named ..._NxD.zip; 1.8 for one trained across setups (the generalist)."""
    try:
        return float(path.stem.rpartition("x")[2])
    except ValueError:
        return 1.8


def test_a_shipped_model_runs_a_trial_through_an_evaluation_spec_and_forms_a_path():
    """docs/learning.md: the shipped behaviours model succeeds in every trial at (10, 0.6), median 14 s; a trial
    that succeeds ends 100 s (the hold) after its path formed."""
    spec = PolicySpec("policies.learned.from_file", {"path": str(MODELS / "ppo_behaviours_10x0.6.zip")})
    result = run_trial(spec, Setup(10, 0.6), seed=5, time_limit=200.0)
    assert result.success and result.path_robots
    assert result.completion_time < 60.0
    assert abs(result.sim_time - (result.completion_time + 100.0)) <= 0.24
