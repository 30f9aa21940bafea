"""Behaviour cloning of the reference controller (`training.imitation`), at the behaviours and the wheels level, and
the shipped clone (issue 13)."""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="cloning needs the `train` extra (stable-baselines3, torch)")

import chainenv  # noqa: E402
from policies.behaviour_wrapper import Primitive  # noqa: E402
from policies.learned import LearnedPolicy, ModelCard  # noqa: E402
from training.clone_data import record  # noqa: E402
from training.imitation import MEMORIES, agreement, features, fit, make_model, parse_args  # noqa: E402

CLONE = Path(__file__).parent.parent / "models" / "clone_behaviours_10x1.8.zip"
GENERALIST = Path(__file__).parent.parent / "models" / "generalist_behaviours.zip"
LAYOUT = chainenv.parallel_env().layout


def _card(memory: str) -> ModelCard:
    frame_stack, previous, flags, tests = MEMORIES[memory]
    return ModelCard.for_layout(LAYOUT, "behaviours", frame_stack=frame_stack, previous_primitive=previous,
                                schema_params="controller", chain_flags=flags, leave_tests=tests)


class _Recording:
    """Wraps a model's `predict` to keep the inputs `LearnedPolicy` builds."""

    def __init__(self, model):
        self.model, self.inputs = model, []

    def predict(self, inputs, deterministic):
        self.inputs.append(inputs.copy())
        return self.model.predict(inputs, deterministic=deterministic)

    def __getattr__(self, name):
        return getattr(self.model, name)


@pytest.mark.parametrize("memory", ["previous", "stack4", "previous+flags", "previous+flags+tests"])
def test_training_features_are_the_inputs_the_policy_builds_when_it_drives(memory):
    """`features` on a learner-driven recording reproduces, row for row, what `LearnedPolicy` fed its model; a
    second episode starts from a clean memory (zeros for the stack and the previous primitive)."""
    card = _card(memory)
    recording = _Recording(make_model(card, net_arch=(16,)))
    learner = LearnedPolicy(recording, card)
    data = record(4, 0.6, [0, 1], 6.0, learner=learner)
    inputs = features(data, card, 4)
    assert np.array_equal(inputs, np.concatenate(recording.inputs))
    first_of_second = np.flatnonzero(data.episode == 1)[:4]
    assert not inputs[first_of_second, :LAYOUT.size * (card.frame_stack - 1)].any()  # the stack's older slots
    size = card.layout.size * card.frame_stack
    if card.previous_primitive:
        assert (data.previous[first_of_second] == -1).all()
        assert not inputs[first_of_second, size:size + len(Primitive)].any()
    if card.chain_flags:  # the finished memory starts afresh too
        assert (data.hold_state[first_of_second] == 0).all()
        assert not inputs[first_of_second, size + len(Primitive)].any()


def test_fitting_learns_the_controllers_choices_better_than_chance():
    card = _card("previous")
    data = record(10, 0.6, [1000], 60.0)
    model = make_model(card, net_arch=(32, 32))
    inputs = features(data, card, 10)
    before = agreement(model, inputs, data.primitives, data.previous)
    losses = fit(model, inputs, data.primitives, epochs=3, batch_size=256, learning_rate=1e-3, seed=0)
    after = agreement(model, inputs, data.primitives, data.previous)
    assert losses[-1] < losses[0]
    assert after["log_likelihood"] > before["log_likelihood"] and after["agreement"] > 0.9


def test_the_shipped_clone_reproduces_the_controllers_primitive_choices_on_held_out_states():
    """docs/learning.md reports the agreement on two held-out 2,000 s episodes; here a short one (seed 3000, used
    by no training run), labelled by the controller driving."""
    policy = LearnedPolicy.load(CLONE, layout=LAYOUT)
    held_out = record(10, 1.8, [3000], 300.0)
    result = agreement(policy.model, features(held_out, policy.card, 10), held_out.primitives, held_out.previous)
    assert result["agreement"] >= 0.99
    assert result["switch_rows"] > 20 and result["switch_agreement"] >= 0.5


@pytest.mark.parametrize("setup", [(5, 1.8), (20, 2.4)])
def test_the_generalist_reproduces_the_controllers_choices_at_other_group_sizes_and_distances(setup):
    """The clone trained across the 18 setups (docs/learning.md, "The generalist"), on a short held-out episode (seed
    3000, used by no training run) at a small and a large group."""
    policy = LearnedPolicy.load(GENERALIST, layout=LAYOUT)
    n_robots, distance = setup
    held_out = record(n_robots, distance, [3000], 300.0)
    result = agreement(policy.model, features(held_out, policy.card, n_robots), held_out.primitives,
                       held_out.previous)
    assert result["agreement"] >= 0.99
    assert result["switch_rows"] > 20 and result["switch_agreement"] >= 0.4


def test_the_clones_memory_resets_between_episodes():
    """After `reset` the clone, sampling its primitives as it is evaluated, acts as a fresh load would on the same
    observations and seed: its previous primitive is forgotten, and the seed fixes its draws."""
    env = chainenv.parallel_env(n_robots=10, prey_distance=1.8)
    used, fresh = (LearnedPolicy.load(CLONE, layout=env.layout, deterministic=False) for _ in range(2))
    observations, _ = env.reset(seed=7)
    used.reset(env.possible_agents, seed=7)
    for _ in range(30):
        observations, *_ = env.step(used.act(observations))
    observations, _ = env.reset(seed=8)
    used.reset(env.possible_agents, seed=8)
    fresh.reset(env.possible_agents, seed=8)
    assert_same_actions(env, observations, used, fresh, steps=30)


def assert_same_actions(env, observations: dict, first, second, steps: int) -> None:
    """Step `env` by `first`'s actions for `steps` steps, requiring `second` to give the same actions each step."""
    for _ in range(steps):
        a, b = first.act(observations), second.act(observations)
        assert all(np.array_equal(a[x], b[x]) for x in env.possible_agents)
        observations, *_ = env.step(a)


def test_probabilities_a_chunk_at_a_time_are_those_of_one_pass():
    """`probabilities` splits its forward pass (to bound memory) without changing what it computes."""
    from training.imitation import probabilities

    model = make_model(_card("previous+flags"), (16, 16))
    inputs = np.random.default_rng(0).random((50, _card("previous+flags").input_size), dtype=np.float32)
    whole = probabilities(model, inputs, chunk=len(inputs))
    assert whole.shape == (50, len(Primitive))
    np.testing.assert_allclose(probabilities(model, inputs, chunk=7), whole, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(whole.sum(axis=1), 1.0, rtol=1e-5)


def test_cli_refuses_a_non_positive_size():
    with pytest.raises(SystemExit):
        parse_args(["--out", "x", "--epochs", "0"])


def test_sampling_with_a_probability_floor_never_draws_a_rare_primitive():
    """With `min_probability` just under 1 the sampling clone takes its most likely primitive, as the deterministic
    one does; a floor outside [0, 1) is refused."""
    env = chainenv.parallel_env(n_robots=10, prey_distance=1.8)
    floored = LearnedPolicy.load(CLONE, layout=env.layout, deterministic=False, min_probability=0.999)
    greedy = LearnedPolicy.load(CLONE, layout=env.layout)
    observations, _ = env.reset(seed=9)
    floored.reset(env.possible_agents, seed=9)
    greedy.reset(env.possible_agents, seed=9)
    assert_same_actions(env, observations, floored, greedy, steps=40)
    with pytest.raises(ValueError, match="min_probability"):
        LearnedPolicy.load(CLONE, min_probability=1.0)


def test_a_clone_across_setups_learns_from_each_and_reports_its_agreement_per_setup(tmp_path):
    """`--setups` with two group sizes: every seed runs on both (rows of 4 and of 6 robots a step, each part
    featurised with its own N), `--focus-setups` gives one of them an extra learner-driven seed, the held-out agreement
    comes per setup, and the clone acts at either N."""
    import json

    from training.imitation import train

    cfg, _ = parse_args(["--out", str(tmp_path), "--setups", "4x0.6", "6x1.2", "--bc-seeds", "1000", "--bc-time",
                         "30", "--dagger-rounds", "1", "--dagger-seeds", "1", "--dagger-time", "12",
                         "--heldout-seeds", "2000", "--heldout-time", "12", "--every", "1", "--epochs", "1",
                         "--net-arch", "16", "--focus-setups", "6x1.2", "--focus-seeds", "1"])
    train(cfg)
    log = json.loads((tmp_path / "imitation.json").read_text())
    bc = record(4, 0.6, [1000], 30.0), record(6, 1.2, [1000], 30.0)
    assert log["rounds"][0]["rows"] == len(bc[0]) + len(bc[1]), "each setup's episodes, all their rows"
    assert log["rounds"][1]["learner_seeds"] == {"every_setup": [1001], "focus_setups": [1002]}
    # no episode this short succeeds, so the learner's run as long as the controller's would
    driven = len(record(4, 0.6, [1001], 12.0)) + len(record(6, 1.2, [1001], 12.0)) + len(record(6, 1.2, [1002], 12.0))
    assert log["rounds"][1]["learner_states_before_training"]["rows"] == driven, "seed 1002 on the focus setup only"
    assert log["rounds"][1]["rows"] == log["rounds"][0]["rows"] + driven, "DAgger added the learner's episodes"
    per_setup = log["rounds"][-1]["heldout"]["per_setup"]
    assert set(per_setup) == {"4x0.6", "6x1.2"}
    assert per_setup["4x0.6"]["rows"] == len(record(4, 0.6, [2000], 12.0))
    for n_robots in (4, 6):
        env = chainenv.parallel_env(n_robots=n_robots, prey_distance=0.6)
        policy = LearnedPolicy.load(tmp_path / "model.zip", layout=env.layout)
        observations, _ = env.reset(seed=0)
        policy.reset(env.possible_agents, seed=0)
        actions = policy.act(observations)
        assert set(actions) == set(env.possible_agents) and all(env.action_space(a).contains(actions[a])
                                                                 for a in actions)
    with pytest.raises(SystemExit):
        parse_args(["--out", "x", "--setups", "10x"])


def test_a_wheels_level_clone_learns_the_controllers_own_actions_and_acts_in_the_envs_action_space(tmp_path):
    """`--level wheels`: BC then a DAgger round on the controller's wheel speeds and LED scores; the fit lowers its
    loss, the clone's held-out wheel error and likelihood beat the untrained network's on the same rows, and the
    saved model is a wheels-level card whose (mean) actions the env takes. A wheels clone with the previous primitive
    is refused."""
    import json

    from evaluation.setups import parse_setup
    from training.imitation import _record, train, wheels_agreement

    arguments = ["--out", str(tmp_path), "--setups", "6x0.6", "--level", "wheels", "--memory", "none", "--bc-seeds",
                 "1000", "1001", "--bc-time", "60", "--dagger-rounds", "1", "--dagger-seeds", "1", "--dagger-time",
                 "20", "--heldout-seeds", "2000", "--heldout-time", "30", "--every", "1", "--epochs", "3",
                 "--net-arch", "32"]
    cfg, _ = parse_args(arguments)
    train(cfg)
    log = json.loads((tmp_path / "imitation.json").read_text())
    assert log["card"]["action_level"] == "wheels" and log["card"]["frame_stack"] == 1
    losses = log["rounds"][0]["losses"]
    assert losses[-1] < losses[0]
    policy = LearnedPolicy.load(tmp_path / "model.zip", deterministic=True)
    setup = parse_setup("6x0.6")
    heldout = _record([setup], [2000], 30.0, {setup.label: cfg.pair})[0][1]
    inputs = features(heldout, policy.card, 6)
    trained = wheels_agreement(policy.model, inputs, heldout.wheels)
    untrained = wheels_agreement(make_model(policy.card, (32,), seed=0), inputs, heldout.wheels)
    logged = log["rounds"][-1]["heldout"]
    assert trained["rows"] == logged["rows"] and trained["agreement"] == logged["agreement"]
    assert trained["wheel_mae"] == pytest.approx(logged["wheel_mae"], abs=1e-6), "the log's figures: the saved model's"
    assert trained["wheel_mae"] < untrained["wheel_mae"] and trained["log_likelihood"] > untrained["log_likelihood"]
    env = chainenv.parallel_env(n_robots=6, prey_distance=0.6)
    observations, _ = env.reset(seed=0)
    policy.reset(env.possible_agents, seed=0)
    for _ in range(3):
        actions = policy.act(observations)
        assert all(env.action_space(a).contains(actions[a]) for a in env.possible_agents)
        observations, *_ = env.step(actions)
    with pytest.raises(SystemExit):
        parse_args(["--out", "x", "--level", "wheels", "--memory", "previous"])


def test_pair_chooses_the_cloned_controller_and_the_cli_refuses_a_bad_one():
    """`--pair` records the controller with that pair (its chain members leave at once with P(c->e) = 1), not the
    paper's; a pair that is not two probabilities is refused."""
    from evaluation.setups import parse_setup
    from training.imitation import _pairs, _record

    cfg, _ = parse_args(["--out", "x", "--setups", "4x0.6", "--pair", "1", "1"])
    assert cfg.pair == (1.0, 1.0)
    (setup, data), = _record([parse_setup("4x0.6")], [1000], 30.0, _pairs(cfg))
    ours = record(4, 0.6, [1000], 30.0, pair=(1.0, 1.0))
    assert np.array_equal(data.primitives, ours.primitives)
    papers = record(4, 0.6, [1000], 30.0)
    shortest = min(len(papers), len(ours))
    assert not np.array_equal(papers.primitives[:shortest], ours.primitives[:shortest])
    for bad in (["0.5"], ["0.5", "0"], ["0.5", "1.5"]):
        with pytest.raises(SystemExit):
            parse_args(["--out", "x", "--pair", *bad])


def test_setup_pairs_label_that_setups_episodes_by_its_own_pair_and_the_cli_refuses_a_bad_one():
    """`--setup-pairs 4x0.6=1,1` records 4x0.6 with the controller with (1, 1) while 6x1.2 keeps `--pair` (the
    paper's); an entry for a setup not run, or not two probabilities, is refused."""
    from evaluation.setups import parse_setup
    from training.imitation import _pairs, _record

    cfg, _ = parse_args(["--out", "x", "--setups", "4x0.6", "6x1.2", "--setup-pairs", "4x0.6=1,1"])
    (_, four), (_, six) = _record([parse_setup("4x0.6"), parse_setup("6x1.2")], [1000], 30.0, _pairs(cfg))
    assert np.array_equal(six.primitives, record(6, 1.2, [1000], 30.0).primitives)
    ours, papers = record(4, 0.6, [1000], 30.0, pair=(1.0, 1.0)), record(4, 0.6, [1000], 30.0)
    assert np.array_equal(four.primitives, ours.primitives)
    shortest = min(len(papers), len(ours))
    assert not np.array_equal(papers.primitives[:shortest], ours.primitives[:shortest])
    for bad in (["10x1.8=1,1"], ["4x0.6=1"], ["4x0.6=0.5,0"], ["4x0.6=a,b"], ["4x0.6"]):
        with pytest.raises(SystemExit):
            parse_args(["--out", "x", "--setups", "4x0.6", "--setup-pairs", *bad])
