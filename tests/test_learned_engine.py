"""Learned models on the compiled engine (`evaluation.learned_engine`, `policies.learned_kernels`): the compiled
decisions are `LearnedPolicy`'s, a trial's result does not depend on its batch, the shipped clone forms paths, the
sweep and compare commands take learned specs under keys with the engine and the model's digest, and bad input is
refused in one line before any trial runs."""

from __future__ import annotations

import copy
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="learned models need the `train` extra (stable-baselines3)")

import torch  # noqa: E402

import chainenv  # noqa: E402
from evaluation import PolicySpec, make_policy  # noqa: E402
from evaluation.cli import main  # noqa: E402
from evaluation.engine import EngineTrial, engine_version, run_compiled  # noqa: E402
from evaluation.learned_engine import LEARNED_POLICY  # noqa: E402
from evaluation.setups import Setup  # noqa: E402
from evaluation.store import Store  # noqa: E402
from evaluation.sweep import SweepError, make_cells, run_sweep  # noqa: E402
from policies import learned_kernels as lk  # noqa: E402
from policies.learned import LearnedPolicy, file_digest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CLONE = ROOT / "models" / "clone_behaviours_10x1.8.zip"
WHEELS = ROOT / "models" / "ppo_wheels_10x0.6.zip"
BEHAVIOURS = ROOT / "models" / "ppo_behaviours_10x0.6.zip"
FRAME_STACK = ROOT / "models" / "experiments" / "ppo_behaviours_fs4_10x0.6.zip"


def spec(path: Path = CLONE, **params) -> PolicySpec:
    """A learned spec as the comparisons write it: the path (relative to the repository) and its digest."""
    return PolicySpec(LEARNED_POLICY, {"path": str(path.relative_to(ROOT)), "digest": file_digest(path)[:19],
                                       **params})


SAMPLED_CLONE = spec(deterministic=0, min_probability=0.002)  # the clone as docs/learning.md evaluates it
FLAGS_CLONE = spec(ROOT / "models" / "clone_flags_behaviours_10x2.4.zip", deterministic=0)  # reads the chain flags


def comparable(result):
    return dataclasses.replace(result, wall_time=0.0)


@pytest.fixture(autouse=True)
def in_repository(monkeypatch):
    monkeypatch.chdir(ROOT)  # the specs' model paths are relative to the repository, as in results/


@pytest.mark.parametrize("clone, distance, steps", [(SAMPLED_CLONE, 1.8, 400), (FLAGS_CLONE, 0.6, 1200)])
def test_the_compiled_decisions_are_the_learned_policys(clone, distance, steps):
    """On the clone's own episode: the same inputs (the chain flags and their memory too), probabilities within
    1e-5 of torch's and, given the same uniform draws, the same sampled primitives at every step."""
    policy = make_policy(clone, seed=None)  # as evaluation builds it (one torch thread)
    card = policy.card
    network = lk.network_of(policy.model)
    env = chainenv.parallel_env(n_robots=10, prey_distance=distance)
    observations, _ = env.reset(seed=3)
    policy.reset(env.possible_agents, seed=3)
    buffers = lk.new_buffers(network, 10)
    inputs = np.zeros((10, network.input_size), dtype=np.float32)
    choices = np.zeros(10, dtype=np.int64)
    hold_state = np.zeros(10, dtype=np.int8)
    held = set()
    flags_on = np.zeros(2, dtype=bool)
    for step in range(steps):
        obs = np.stack([observations[a] for a in env.possible_agents])
        previous = np.zeros(10, dtype=np.int64) if policy.choices is None else policy.choices
        lk.model_input(obs, previous, step > 0, True, hold_state, card.chain_flags, card.leave_tests, card.ir_count,
                       card.blobs_per_colour, inputs, 0)
        np.testing.assert_array_equal(inputs, policy._model_input(obs))
        if card.chain_flags:
            flags_on |= inputs[:, -2:].any(axis=0) > 0
        logits = lk.forward(inputs, 10, network.weights, network.biases, network.layers, buffers)
        with torch.no_grad():
            expected = policy.model.policy.get_distribution(torch.as_tensor(inputs)).distribution.probs.numpy()
        z = logits[:, :network.outputs].astype(np.float64)
        probs = np.exp(z - z.max(axis=1, keepdims=True))
        np.testing.assert_allclose(probs / probs.sum(axis=1, keepdims=True), expected, atol=1e-5)
        draws = copy.deepcopy(policy._rng).random((10, 1))[:, 0]  # the policy's next draws, replayed
        lk.choose_primitives(logits, 0, network.outputs, False, policy.min_probability, draws,
                             np.zeros(network.outputs), choices)
        actions = policy.act(observations)
        np.testing.assert_array_equal(choices, policy.choices, err_msg=f"step {step}")
        if card.chain_flags:  # the memory is kept for a model that reads the flags, as in the engine
            lk.update_hold_memory(obs, choices, card.ir_count, card.blobs_per_colour, hold_state)
        np.testing.assert_array_equal(hold_state, policy.hold_state)
        held.update(policy.choices.tolist())
        observations, _, terminations, truncations, _ = env.step(actions)
        if any(terminations.values()) or any(truncations.values()):
            break
    assert len(held) >= 3  # searching, passing along chains and holding all occurred
    assert flags_on.all() == card.chain_flags  # a flags clone met a finished robot and a tail


def test_the_compiled_wheel_actions_are_the_wheels_models():
    policy = make_policy(spec(WHEELS), seed=None)
    network = lk.network_of(policy.model)
    env = chainenv.parallel_env(n_robots=10, prey_distance=0.6)
    observations, _ = env.reset(seed=0)
    policy.reset(env.possible_agents, seed=0)
    actions = np.zeros((10, 6), dtype=np.float32)
    for _ in range(100):
        obs = np.stack([observations[a] for a in env.possible_agents])
        means = lk.forward(obs, 10, network.weights, network.biases, network.layers, lk.new_buffers(network, 10))
        lk.wheel_actions(means, 0, actions)
        expected = policy.act(observations)
        np.testing.assert_allclose(actions, np.stack([expected[a] for a in env.possible_agents]), atol=1e-5)
        observations, *_ = env.step(expected)


def test_a_rows_outputs_are_the_same_bits_whatever_rows_share_the_call():
    network = lk.network_of(LearnedPolicy.load(CLONE).model)
    rows = np.random.default_rng(0).standard_normal((203, network.input_size)).astype(np.float32)
    together = lk.forward(rows, len(rows), network.weights, network.biases, network.layers,
                          lk.new_buffers(network, len(rows))).copy()
    for start, count in ((0, 1), (5, 3), (17, 10), (100, 5), (190, 13)):
        alone = lk.forward(rows[start:start + count].copy(), count, network.weights, network.biases,
                           network.layers, lk.new_buffers(network, count))
        np.testing.assert_array_equal(alone, together[start:start + count])


def test_a_trial_alone_and_in_batches_gives_the_same_result_and_the_clone_forms_paths_at_10_1_2():
    trials = [EngineTrial(Setup(10, 1.2), seed, learned=SAMPLED_CLONE, time_limit=600.0,
                          sample_times=(0.0, 300.0) if seed % 4 == 0 else ()) for seed in range(16)]
    in_batch = [comparable(r) for r in run_compiled(trials)]  # one batch of 16
    order = np.random.default_rng(1).permutation(len(trials))
    refilled = run_compiled([trials[i] for i in order], batch_size=5)  # other neighbours, slots refilled
    assert [comparable(refilled[list(order).index(i)]) for i in range(len(trials))] == in_batch
    assert [comparable(run_compiled([t])[0]) for t in trials] == in_batch
    successes = [r for r in in_batch if r.success]
    assert len(successes) >= 8, [r.completion_time for r in in_batch]
    assert all(r.path_robots and r.completion_time + 100.0 <= r.sim_time + 1e-6 for r in successes)
    sampled = [r for r in in_batch if r.samples]
    assert sampled and all(s.behaviours is None and 0 <= s.exploration <= 1 for r in sampled for s in r.samples)


@pytest.mark.parametrize("path", [WHEELS, BEHAVIOURS])
def test_the_ppo_models_run_on_the_engine_alone_as_in_a_batch_and_the_behaviours_one_forms_paths(path):
    """The wheels level, and a behaviours model deciding every 8 control steps with the PPO models' primitives."""
    trials = [EngineTrial(Setup(10, 0.6), seed, learned=spec(path), time_limit=200.0) for seed in range(4)]
    in_batch = [comparable(r) for r in run_compiled(trials)]
    assert [comparable(run_compiled([t])[0]) for t in trials] == in_batch
    assert all(r.steps > 0 for r in in_batch)
    if path == BEHAVIOURS:  # 100 % at (10, 0.6) on the env path, median 14 s (docs/learning.md)
        assert sum(r.success for r in in_batch) >= 2, [r.first_path_time for r in in_batch]


@pytest.mark.parametrize("learned, overrides, words", [
    (PolicySpec(LEARNED_POLICY, {"path": "models/no_such.zip", "digest": "sha256-0123456789ab"}), {},
     "no model file models/no_such.zip"),
    (PolicySpec(LEARNED_POLICY, {"path": "models/clone_behaviours_10x1.8.zip"}), {},
     f"add digest={file_digest(CLONE)[:19]} to the spec"),
    (PolicySpec(LEARNED_POLICY, {"path": "models/clone_behaviours_10x1.8.zip", "digest": "sha256-0123456789ab"}),
     {}, "the file changed, or the digest is wrong"),
    (spec(), {"ir_count": 8}, "trained for observations of 83 values .* this setup's have 76"),
    (spec(FRAME_STACK), {}, "without a frame stack"),
    (spec(WHEELS, deterministic=0), {}, "samples behaviours-level models only"),
    (spec(temperature=2), {}, "unexpected keyword argument 'temperature'"),
])
def test_bad_learned_input_is_refused_in_one_line_before_any_trial_runs(learned, overrides, words, tmp_path):
    good = EngineTrial(Setup(10, 1.2), 0, time_limit=12.0)
    with pytest.raises(ValueError, match=words) as error:
        run_compiled([good, EngineTrial(Setup(10, 1.2), 1, learned=learned, config_overrides=overrides)])
    assert "\n" not in str(error.value) and "policies.learned.from_file" in str(error.value)
    with Store(tmp_path / "x.db") as store:
        with pytest.raises(SweepError, match=words):
            run_sweep(make_cells([PolicySpec("reference"), learned], [Setup(10, 1.2)], [0], 12.0,
                                 config_overrides=overrides), store, workers=1, progress=False, engine="compiled")
        assert store.trials() == []


def test_compare_runs_the_clone_and_the_controller_on_the_engine_under_keys_with_the_engine_and_digest(tmp_path,
                                                                                                         capsys):
    out = tmp_path / "cmp"
    text = f"{LEARNED_POLICY}:" + ",".join(f"{k}={v}" for k, v in SAMPLED_CLONE.params.items())
    assert main(["compare", "--policies", "reference", text, "--setups", "10x1.2", "--seeds", "0-1",
                 "--time-limit", "60", "--out", str(out), "--workers", "1", "--no-progress",
                 "--engine", "compiled"]) == 0
    table, _, paired = (out / "compare.md").read_text().partition("## Paired against")
    assert table.count("| 10x1.2 |") == 2 and LEARNED_POLICY in table
    assert paired.count("| 10x1.2 |") == 1 and LEARNED_POLICY in paired
    with Store(out / "compare.db", read_only=True) as store:
        rows = store.trials()
    learned = [r for r in rows if r["policy"] == LEARNED_POLICY]
    assert len(rows) == 4 and len(learned) == 2 and all(r["status"] == "ok" for r in rows)
    assert {r["code_version"] for r in rows} == {engine_version("compiled")}
    assert all(json.loads(r["params"])["digest"] == file_digest(CLONE)[:19] for r in learned)
    capsys.readouterr()
    assert main(["sweep", "--policies", f"{LEARNED_POLICY}:path=models/clone_behaviours_10x1.8.zip",
                 "--setups", "10x1.2", "--seeds", "0", "--time-limit", "12", "--db", str(tmp_path / "n.db"),
                 "--workers", "1", "--no-progress", "--engine", "compiled"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "add digest=sha256-" in error


def test_the_engine_runs_the_reference_without_torch_and_names_the_extra_a_learned_model_needs():
    code = ("import sys; sys.modules['torch'] = None; sys.modules['stable_baselines3'] = None\n"
            "from evaluation.engine import EngineTrial, run_compiled\n"
            "from evaluation.learned_engine import LEARNED_POLICY\n"
            "from evaluation.policies import PolicySpec\n"
            "from evaluation.setups import Setup\n"
            "print(run_compiled([EngineTrial(Setup(5, 0.6), 0, time_limit=12.0)])[0].steps)\n"
            "spec = PolicySpec(LEARNED_POLICY, {'path': 'models/clone_behaviours_10x1.8.zip', "
            f"'digest': '{file_digest(CLONE)[:19]}'}})\n"
            "try:\n    run_compiled([EngineTrial(Setup(10, 1.2), 0, learned=spec)])\n"
            "except ValueError as error:\n    print(error)\n")
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    steps, message = result.stdout.splitlines()
    assert int(steps) == 100 and "train" in message and "torch" in message


def test_a_model_made_for_the_controllers_along_motion_runs_with_it(tmp_path):
    """The card's explore motion reaches the compiled primitives: the same network with 'orbit' and with 'along'
    drives the same trials differently, each the same alone as in a batch."""
    from policies.learned import ModelCard
    from training.imitation import make_model

    layout = chainenv.parallel_env(n_robots=10, prey_distance=1.2).layout
    results = {}
    for explore in ("orbit", "along"):
        card = ModelCard.for_layout(layout, "behaviours", previous_primitive=True, schema_params="controller",
                                    explore=explore)
        path = tmp_path / f"{explore}.zip"
        make_model(card, net_arch=(8,)).save(path)
        learned = PolicySpec(LEARNED_POLICY, {"path": str(path), "digest": file_digest(path)[:19],
                                              "deterministic": 0})
        trials = [EngineTrial(Setup(10, 1.2), seed, learned=learned, time_limit=300.0,
                              sample_times=(100.0, 200.0, 300.0)) for seed in range(3)]
        results[explore] = [comparable(r) for r in run_compiled(trials)]
        assert [comparable(run_compiled([t])[0]) for t in trials] == results[explore]
    assert results["orbit"] != results["along"]
