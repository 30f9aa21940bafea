"""Short real PPO runs on the adapter: train, save, load as a policy and act; seeded runs are reproducible;
the CLI writes a model, checkpoints and TensorBoard events, and resumes from a checkpoint."""

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="the training tests need the `train` extra (stable-baselines3)")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

import chainenv  # noqa: E402
from evaluation import Setup, run_trial  # noqa: E402
from policies.learned import LearnedPolicy, ModelCard, attach_card  # noqa: E402
from training import train_ppo  # noqa: E402
from training.vec_env import ParallelVecEnv  # noqa: E402

TINY = ["--robots", "3", "--distance", "0.6", "--copies", "1", "--n-steps", "128", "--batch-size", "64",
        "--n-epochs", "2", "--episode-time", "30", "--no-progress"]


def small_ppo(seed, steps, n_steps=64):
    venv = VecMonitor(ParallelVecEnv(lambda: chainenv.parallel_env(n_robots=3, prey_distance=0.6, max_cycles=100), 2))
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=64, n_epochs=2, seed=seed, device="cpu")
    attach_card(model, ModelCard.for_layout(venv.get_attr("layout", indices=0)[0], "wheels"))
    return model.learn(steps)


def test_ppo_trains_saves_loads_and_acts_on_a_fresh_env(tmp_path):
    model = small_ppo(seed=0, steps=2000)
    assert model.num_timesteps >= 2000
    model.save(tmp_path / "model.zip")
    env = chainenv.parallel_env(n_robots=3, prey_distance=0.6)
    policy = LearnedPolicy.load(tmp_path / "model.zip", layout=env.layout)
    observations, _ = env.reset(seed=5)
    policy.reset(env.agents, seed=5)
    for _ in range(20):
        actions = policy.act(observations)
        assert set(actions) == set(env.agents)
        assert all(a.shape == (6,) and np.all(np.abs(a) <= 1) for a in actions.values())
        observations, *_ = env.step(actions)
    trial = run_trial(policy, Setup(3, 0.6), seed=1, time_limit=5.0)
    assert trial.steps == 42 and not trial.success


def test_ppo_with_the_same_seed_learns_the_same_parameters():
    first, second, other = (small_ppo(seed, steps=128, n_steps=32) for seed in (4, 4, 5))
    params = [m.policy.parameters_to_vector() for m in (first, second, other)]
    assert np.array_equal(params[0], params[1])
    assert not np.array_equal(params[0], params[2])


def test_cli_tiny_run_writes_a_model_checkpoints_and_tensorboard_events_then_resumes(tmp_path):
    out = tmp_path / "run"
    train_ppo.main([*TINY, "--total-steps", "1000", "--checkpoint-every", "600", "--out", str(out)])
    assert (out / "model.zip").is_file()
    assert list((out / "tb").glob("ppo_*/events.out.tfevents.*"))
    checkpoints = sorted((out / "checkpoints").glob("ppo_*_steps.zip"))
    assert checkpoints
    assert json.loads((out / "train_config.json").read_text())["total_steps"] == 1000
    LearnedPolicy.load(out / "model.zip")  # the final model carries its card
    resumed = tmp_path / "resumed"
    train_ppo.main([*TINY, "--total-steps", "1400", "--resume", str(checkpoints[0]), "--out", str(resumed),
                    "--eval-trials", "1", "--eval-time", "6"])
    assert PPO.load(resumed / "model.zip").num_timesteps >= 1400
    assert json.loads((resumed / "eval.json").read_text())["seeds"] == [train_ppo.EVAL_SEED_BASE]


def test_cli_refuses_bad_options():
    with pytest.raises(SystemExit):
        train_ppo.parse_args(["--copies", "0"])
    with pytest.raises(SystemExit):
        train_ppo.parse_args(["--action-level", "joints"])
    with pytest.raises(SystemExit):
        train_ppo.parse_args(["--decision-steps", "8"])  # wheels decide every control step
    cfg = train_ppo.parse_args(["--distance", "0.6", "1.2", "--action-level", "behaviours", "--decision-steps", "8"])
    assert cfg.distance == (0.6, 1.2) and cfg.action_level == "behaviours" and cfg.decision_steps == 8
    assert cfg.env_fields(0.6)["shaping_gamma"] == pytest.approx(cfg.gamma ** (1 / 8))


def test_cli_behaviours_run_with_decision_steps_and_frame_stack_evaluates_its_model(tmp_path):
    out = tmp_path / "bk"
    train_ppo.main([*TINY, "--action-level", "behaviours", "--decision-steps", "2", "--frame-stack", "2",
                    "--total-steps", "400", "--out", str(out), "--eval-trials", "1", "--eval-time", "6"])
    card = LearnedPolicy.load(out / "model.zip").card
    assert (card.action_level, card.decision_steps, card.frame_stack) == ("behaviours", 2, 2)
    assert json.loads((out / "eval.json").read_text())["setup"] == "10x0.6".replace("10", "3")


def test_curves_are_written_from_a_runs_tensorboard_logs(tmp_path):
    from PIL import Image

    from training import curves

    out = tmp_path / "run"
    train_ppo.main([*TINY, "--total-steps", "1600", "--out", str(out)])
    csv_path, png_path = curves.write_curves([out], tmp_path / "curves")
    rows = csv_path.read_text().splitlines()
    assert rows[0] == "run,tag,step,value"
    assert any(",charts/success_rate," in r for r in rows) and any(",charts/episodic_return," in r for r in rows)
    image = np.asarray(Image.open(png_path).convert("L"))
    assert image.shape[1] > image.shape[0] > 200 and image.std() > 10  # a drawn figure, not a blank page
    with pytest.raises(SystemExit):
        curves.main([str(tmp_path / "no_such_run"), "--out", str(tmp_path / "x")])
