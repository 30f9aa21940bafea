"""Fine-tuning the clone with real SB3 on the real compiled engine (training.finetune): the BC term is nothing at
bc_coef 0 and holds the policy near the clone when large, the critic warm-up moves the critic only, the previous
primitive and the chain flags reach the model as `LearnedPolicy` builds them, bad options are one line, and a
fine-tuned model carries the clone's card, loads and acts."""

import math
from pathlib import Path

import numpy as np
import pytest
import torch

pytest.importorskip("stable_baselines3", reason="the training tests need the `train` extra (stable-baselines3)")

from stable_baselines3 import PPO  # noqa: E402

import chainenv  # noqa: E402
from policies.behaviour_kernels import executor_constants  # noqa: E402
from policies.chain_flags import FINISHED_HOLD  # noqa: E402
from policies.learned import SCHEMA_PARAMS, LearnedPolicy, previous_one_hot  # noqa: E402
from training import curves, train_ppo  # noqa: E402
from training.engine_vec_env import EngineVecEnv  # noqa: E402
from training.finetune import FineTuneSchedule, RegularisedPPO, kl_to_clone, load_clone  # noqa: E402
from training.vec_env import PreviousPrimitive  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CLONE = ROOT / "models" / "clone_along_behaviours_10x1.8.zip"
FLAGS_CLONE = ROOT / "models" / "clone_tests_behaviours_10x1.8.zip"  # the chain flags and the leave tests
CLONE_OPTIONS = ["--action-level", "behaviours", "--previous-primitive", "--schema-params", "controller",
                 "--explore", "along", "--engine", "compiled"]
TINY = ["--robots", "3", "--distance", "0.6", "--copies", "2", "--n-steps", "64", "--batch-size", "128",
        "--n-epochs", "2", "--episode-time", "30", "--no-progress", *CLONE_OPTIONS]


def config(tmp_path, *options):
    return train_ppo.parse_args([*TINY, "--resume", str(CLONE), "--out", str(tmp_path / "run"), *options])


def fine_tune(cfg, schedule=None, clone=None, steps=768):
    """The clone continued by PPO for `steps` on cfg's compiled envs (`train_ppo.make_model`), optionally with
    another schedule and BC target than cfg's."""
    torch.set_num_threads(1)
    model = train_ppo.make_model(cfg, train_ppo.make_vec_env(cfg, cfg.distance[0]))
    if schedule is not None:
        model.regularise(clone, schedule)
    return model.learn(steps)


def parameters(model):
    return np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])


def held_out_inputs(n=1500):
    """Clone inputs from the clone's own run in TINY's setup (3 robots, D = 0.6) on seeds no training run here uses:
    the BC term acts on the states the policy visits, so that is where it must hold it near the clone."""
    venv = PreviousPrimitive(EngineVecEnv([chainenv.make_config(n_robots=3, prey_distance=0.6)] * 2, "behaviours",
                                          1, "controller", "along"))
    venv.seed(77)
    obs, rows = venv.reset(), []
    model = PPO.load(CLONE, device="cpu")
    while sum(len(r) for r in rows) < n:
        rows.append(obs)
        obs = venv.step(model.predict(obs, deterministic=False)[0])[0]
    return torch.as_tensor(np.concatenate(rows)[:n])


def test_bc_coef_zero_updates_as_plain_ppo_bit_for_bit(tmp_path):
    cfg = config(tmp_path, "--learning-rate", "1e-3")
    clone = load_clone(CLONE)  # a BC target present, weight 0: only its KL is measured
    with_target = fine_tune(cfg, FineTuneSchedule(bc_coef=0.0), clone)
    plain = fine_tune(cfg)
    assert isinstance(plain, RegularisedPPO) and plain.clone is None
    again = PPO.load(CLONE, env=train_ppo.make_vec_env(cfg, 0.6), device="cpu", n_steps=64, batch_size=128,
                     n_epochs=2, learning_rate=1e-3, gamma=cfg.gamma, ent_coef=0.0, seed=cfg.seed).learn(768)
    np.testing.assert_array_equal(parameters(with_target), parameters(plain))
    np.testing.assert_array_equal(parameters(plain), parameters(again))  # SB3's own PPO, the same updates
    assert not np.array_equal(parameters(plain), parameters(PPO.load(CLONE)))  # and they did move the policy


def test_a_large_bc_coef_keeps_the_policy_nearer_the_clone(tmp_path):
    # a large entropy bonus pulls the policy away from the confident clone within a few updates
    cfg = config(tmp_path, "--learning-rate", "3e-3", "--ent-coef", "0.5")
    clone = load_clone(CLONE)
    inputs = held_out_inputs()
    kl = {}
    for coef in (0.0, 10.0):
        model = fine_tune(cfg, FineTuneSchedule(bc_coef=coef), clone, steps=3072)
        with torch.no_grad():
            kl[coef] = (model.rollout_kl(), kl_to_clone(model.policy, clone, inputs).item())
    assert min(kl[0.0]) > 0.1, kl  # without the term, PPO moved the policy away (on its rollout and held out)
    assert kl[10.0][0] < 0.01 * kl[0.0][0] and kl[10.0][1] < 0.01 * kl[0.0][1], kl


def test_the_critic_warm_up_moves_the_critic_and_not_the_actor(tmp_path):
    cfg = config(tmp_path, "--learning-rate", "1e-3", "--critic-warmup-steps", "10000")
    model = fine_tune(cfg)
    clone = PPO.load(CLONE).policy
    for name, before in clone.state_dict().items():
        after = model.policy.state_dict()[name]
        if name.startswith(("mlp_extractor.policy_net", "action_net")):
            assert torch.equal(before, after), name
        elif name.startswith(("mlp_extractor.value_net", "value_net")):
            assert not torch.equal(before, after), name


def test_the_schedule_warms_up_then_decays_linearly_to_zero():
    schedule = FineTuneSchedule(bc_coef=2.0, bc_decay_steps=100, critic_warmup_steps=50)
    assert [schedule.bc_weight(t) for t in (0, 50, 51, 100, 150, 1000)] == pytest.approx([0, 0, 1.98, 1.0, 0, 0])
    assert schedule.actor_frozen(50) and not schedule.actor_frozen(51)
    assert FineTuneSchedule(bc_coef=0.5).bc_weight(10**9) == 0.5  # no decay: constant
    for bad, match in [({"bc_coef": -1.0}, "bc_coef"), ({"bc_coef": math.inf}, "bc_coef"),
                       ({"bc_decay_steps": -1}, "bc_decay_steps"), ({"critic_warmup_steps": 1.5}, "critic_warmup")]:
        with pytest.raises(ValueError, match=match):
            FineTuneSchedule(**bad)
    with pytest.raises(ValueError, match="needs a clone"):
        RegularisedPPO.regularise(PPO.load(CLONE), None, FineTuneSchedule(bc_coef=1.0))


def test_the_previous_primitive_reaches_the_model_as_learned_policy_builds_it():
    venv = PreviousPrimitive(EngineVecEnv([chainenv.make_config(n_robots=3, prey_distance=0.6, max_cycles=3)],
                                          "behaviours", 1, "controller", "along"))
    assert venv.observation_space == PPO.load(CLONE).observation_space
    np.testing.assert_array_equal(venv.venv.behaviours.fixed[2], executor_constants(SCHEMA_PARAMS["controller"],
                                                                                    "along"))
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (3, 88) and not obs[:, 83:].any()  # no decision yet: zeros, as LearnedPolicy's first step
    for choices in ([1, 3, 4], [0, 2, 2]):
        obs, _, dones, infos = venv.step(np.array(choices))
    np.testing.assert_array_equal(obs[:, 83:], previous_one_hot(np.array(choices)))
    obs, _, dones, infos = venv.step(np.array([4, 4, 0]))  # the third step ends the episode (max_cycles 3)
    assert dones.all() and not obs[:, 83:].any()
    np.testing.assert_array_equal(np.stack([i["terminal_observation"][83:] for i in infos]),
                                  previous_one_hot(np.array([4, 4, 0])))


def test_the_chain_flags_reach_the_model_as_learned_policy_builds_them_across_episode_ends():
    """A flags clone driven through PreviousPrimitive (deterministic) makes, at every step, the choice a
    LearnedPolicy fed the same raw observations makes: the two build the same input, finished memory included."""
    n, envs = 10, 2
    base = EngineVecEnv([chainenv.make_config(n_robots=n, prey_distance=0.6, max_cycles=200)] * envs, "behaviours",
                        1, "controller", "along")
    venv = PreviousPrimitive(base, chain_flags=True, leave_tests=True)
    model = PPO.load(FLAGS_CLONE, device="cpu")
    assert venv.observation_space == model.observation_space
    agents = [f"robot_{i}" for i in range(n)]
    policies = [LearnedPolicy.load(FLAGS_CLONE) for _ in range(envs)]
    venv.seed(0)
    obs = venv.reset()
    for policy in policies:
        policy.reset(agents)
    size = base.layout.size
    finished = ends = 0
    for _ in range(450):
        choices = model.predict(obs, deterministic=True)[0]
        for b, policy in enumerate(policies):
            policy.act(dict(zip(agents, obs[b * n:(b + 1) * n, :size])))
            np.testing.assert_array_equal(policy.choices, choices[b * n:(b + 1) * n])
            finished += int(np.sum(policy.hold_state == FINISHED_HOLD))
        obs, _, dones, infos = venv.step(choices)
        for b in np.flatnonzero(dones[::n]).tolist():
            ends += 1
            terminal = np.stack([infos[i]["terminal_observation"] for i in range(b * n, (b + 1) * n)])
            np.testing.assert_array_equal(terminal[:, size + 5], policies[b].hold_state == FINISHED_HOLD)
            policies[b].reset(agents)
    assert finished > 0 and ends >= 2  # finished robots were seen, and memories were reset at episode ends


@pytest.mark.parametrize("options, words", [
    (["--bc-coef", "-1"], "argument --bc-coef: -1.0 must be a finite number >= 0"),
    (["--bc-coef", "nan"], "argument --bc-coef: nan must be"),
    (["--bc-decay-steps", "-5"], "argument --bc-decay-steps: -5 must be >= 0"),
    (["--critic-warmup-steps", "-1"], "argument --critic-warmup-steps: -1 must be >= 0"),
    (["--bc-coef", "1"], "argument --bc-coef: 1.0 needs a clone"),
    (["--bc-model", "no_such.zip"], "argument --bc-model: no model file no_such.zip"),
    (["--previous-primitive"], "argument --previous-primitive: needs --action-level behaviours"),
    (["--action-level", "behaviours", "--previous-primitive", "--frame-stack", "2"],
     "argument --previous-primitive: not with --frame-stack"),
    (["--action-level", "behaviours", "--schema-params", "controller"],
     "argument --schema-params: 'controller' needs --action-level behaviours and --engine compiled"),
    (["--explore", "along", "--engine", "compiled"], "argument --explore: 'along' needs --action-level behaviours"),
    (["--explore", "sideways"], "argument --explore: invalid choice"),
    (["--action-level", "behaviours", "--chain-flags"], "argument --chain-flags: needs --previous-primitive"),
    (["--action-level", "behaviours", "--leave-tests"], "argument --leave-tests: needs --previous-primitive"),
])
def test_bad_fine_tuning_options_are_one_line_naming_the_argument(options, words, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        train_ppo.parse_args([*options, "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and words in err, err
    assert len(err.strip().splitlines()) == 2, err  # a short usage line, then the error


def test_a_bc_model_made_for_another_run_is_refused_in_one_line(tmp_path, capsys):
    other = tmp_path / "other"
    train_ppo.main(["--robots", "3", "--distance", "0.6", "--copies", "1", "--n-steps", "32", "--batch-size", "32",
                    "--n-epochs", "1", "--episode-time", "6", "--total-steps", "32", "--no-progress",
                    "--action-level", "behaviours", "--out", str(other)])
    assert train_ppo.main([*TINY, "--total-steps", "256", "--resume", str(CLONE), "--bc-coef", "1",
                           "--bc-model", str(other / "model.zip"), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --bc-model") and "previous_primitive=False" in err and len(err.splitlines()) == 1


def test_cli_fine_tunes_the_clone_and_the_model_loads_with_its_card_and_acts(tmp_path):
    out = tmp_path / "run"
    assert train_ppo.main([*TINY, "--resume", str(CLONE), "--out", str(out), "--total-steps", "1200",
                           "--bc-coef", "1", "--bc-decay-steps", "600", "--critic-warmup-steps", "300"]) == 0
    policy = LearnedPolicy.load(out / "model.zip", deterministic=False)
    assert policy.card == LearnedPolicy.load(CLONE).card
    assert policy.model.num_timesteps >= 1200 and not hasattr(policy.model, "clone")  # saved as plain PPO
    assert curves.main([str(out), "--fine-tuning", "--out", str(tmp_path / "curves")]) == 0
    rows = (tmp_path / "curves.csv").read_text().splitlines()
    assert any(",train/kl_to_clone," in r for r in rows) and (tmp_path / "curves.png").is_file()
    env = chainenv.parallel_env(n_robots=3, prey_distance=0.6)
    observations, _ = env.reset(seed=5)
    policy.reset(env.agents, seed=5)
    for _ in range(30):
        actions = policy.act(observations)
        assert all(a.shape == (6,) and np.all(np.abs(a) <= 1) for a in actions.values())
        observations, *_ = env.step(actions)
    assert set(policy.choices.tolist()) <= set(range(5))


def test_cli_fine_tunes_a_flags_clone_which_keeps_its_card(tmp_path):
    out = tmp_path / "run"
    assert train_ppo.main([*TINY, "--chain-flags", "--leave-tests", "--resume", str(FLAGS_CLONE), "--out", str(out),
                           "--total-steps", "600", "--bc-coef", "1"]) == 0
    policy = LearnedPolicy.load(out / "model.zip")
    assert policy.card == LearnedPolicy.load(FLAGS_CLONE).card and policy.card.chain_flags
    assert policy.model.num_timesteps >= 600


def test_a_flags_clone_without_the_flags_options_is_refused_in_one_line(tmp_path, capsys):
    assert train_ppo.main([*TINY, "--total-steps", "256", "--resume", str(FLAGS_CLONE),
                           "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --resume") and "chain_flags=True" in err and len(err.splitlines()) == 1
