"""Short real PPO runs on the adapter: train, save, load as a policy and act; seeded runs are reproducible;
the CLI writes a model, checkpoints and TensorBoard events, and resumes from a checkpoint."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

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

ROOT = Path(__file__).resolve().parents[1]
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


def test_cli_refuses_a_folder_that_holds_a_run_unless_resume_or_overwrite(tmp_path, capsys):
    out = tmp_path / "run"
    train_ppo.main([*TINY, "--total-steps", "200", "--out", str(out)])
    model = (out / "model.zip").read_bytes()
    with pytest.raises(SystemExit) as exit_info:
        train_ppo.main([*TINY, "--total-steps", "200", "--out", str(out)])
    assert exit_info.value.code == 2 and "already holds a run" in capsys.readouterr().err
    assert (out / "model.zip").read_bytes() == model and len(list((out / "tb").iterdir())) == 1
    assert train_ppo.main([*TINY, "--total-steps", "200", "--out", str(out), "--overwrite"]) == 0
    assert len(list((out / "tb").iterdir())) == 1, "the old run's TensorBoard events were kept beside the new ones"
    assert train_ppo.main([*TINY, "--total-steps", "400", "--out", str(out), "--resume", str(out / "model.zip")]) == 0
    assert PPO.load(out / "model.zip").num_timesteps >= 400


@pytest.mark.parametrize("make, words", [
    (lambda p: None, ["argument --resume", "no model file"]),
    (lambda p: p.write_text("{}"), ["argument --resume", "not a zip file"]),
])
def test_cli_resume_from_a_missing_or_non_zip_file_is_one_line(make, words, tmp_path, capsys):
    model = tmp_path / "x.zip"
    make(model)
    with pytest.raises(SystemExit) as exit_info:
        train_ppo.main([*TINY, "--total-steps", "200", "--out", str(tmp_path / "run"), "--resume", str(model)])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and all(w in err for w in words) and "x.zip.zip" not in err, err
    assert len(err.strip().splitlines()) == 2, err  # a short usage line, then the error
    assert not (tmp_path / "run").exists()


def test_cli_resume_from_a_model_of_another_layout_is_one_line_and_writes_nothing(tmp_path, capsys):
    other = tmp_path / "other"
    train_ppo.main([*TINY, "--total-steps", "200", "--out", str(other), "--set", "ir_count=8"])
    assert train_ppo.main([*TINY, "--total-steps", "400", "--out", str(tmp_path / "run"), "--resume",
                           str(other / "model.zip")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --resume") and "ir_count=8" in err and "ir_count=15" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "run").exists()


def test_ctrl_c_saves_the_model(tmp_path):
    out = tmp_path / "run"
    command = [sys.executable, "-m", "training.train_ppo", *TINY, "--total-steps", "10000000", "--out", str(out)]
    run = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(out.glob("tb/ppo_*")) and time.monotonic() < deadline and run.poll() is None:
        time.sleep(0.1)
    time.sleep(2.0)  # well inside learn()
    run.send_signal(signal.SIGINT)
    try:
        _, err = run.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        run.kill()
        pytest.fail(f"still training 120 s after Ctrl-C: {run.communicate()[1][-2000:]}")
    assert run.returncode == 130, err
    assert "interrupted at" in err and "Traceback" not in err, err
    assert PPO.load(out / "model.zip").num_timesteps > 0
    assert {p.name for p in out.iterdir()} <= set(train_ppo.RUN_OUTPUTS)  # no temporary file left


def test_cli_resume_from_a_clone_that_reads_chain_flags_is_one_line_and_writes_nothing(tmp_path, capsys):
    """PPO's wrappers build no chain flags, so a flags clone cannot be fine-tuned: refused before anything runs."""
    clone = ROOT / "models" / "clone_tests_behaviours_10x1.8.zip"
    assert train_ppo.main(["--robots", "10", "--distance", "1.8", "--action-level", "behaviours",
                           "--previous-primitive", "--schema-params", "controller", "--explore", "along",
                           "--engine", "compiled", "--total-steps", "400", "--out", str(tmp_path / "run"),
                           "--resume", str(clone)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --resume") and "chain_flags=True" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "run").exists()
