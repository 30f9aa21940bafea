"""Cloning data (`training.clone_data`) is the reference controller's own decisions on the same steps (issue 13)."""

import numpy as np
import pytest

import chainenv
from chainenv.layout import BLOB_VALID
from policies import ChainController
from policies.behaviour_wrapper import BehaviourExecutor, Primitive
from policies.controller import CHAIN, EXPLORE, FINISHED, SEARCH
from policies.learned import SCHEMA_PARAMS, ModelCard
from policies.protocol import default_policy_seed
from training.clone_data import Demonstrations, primitive_labels, record, sync_controller

SEED = 2


@pytest.fixture(scope="module")
def demonstrations():
    """A controller-driven episode at (10, 1.2) long enough for chains, a path and robots leaving (with Explore ->
    Chain (ii) read literally, an explorer that sees the prey joins at once: no robot finishes or heads for it)."""
    return record(10, 1.2, [SEED], 400.0)


def test_recorded_steps_are_the_controllers_own_actions_and_its_primitives_reproduce_them(demonstrations):
    """A fresh controller on the same seeds sees the recorded observations and takes the recorded wheels + LED
    action, step for step. Its labels, executed by the primitives with the controller's parameters and memory
    (followed colour, circling way, previous primitive), give the same action on (almost) every step of the
    one-to-one rows of the mapping; searchers differ only in their random turns (other draws), finished robots by
    design (HOLD is not their motion)."""
    env = chainenv.parallel_env(n_robots=10, prey_distance=1.2)
    observations, _ = env.reset(seed=SEED)
    agents = env.possible_agents
    controller = ChainController(layout=env.layout)
    controller.reset(agents, seed=default_policy_seed(SEED))
    executor = BehaviourExecutor(env.layout, SCHEMA_PARAMS["controller"], explore="along")
    executor.reset(len(agents))
    same, leds_same, kinds = [], [], []
    steps = len(demonstrations) // len(agents)
    for step in range(steps):
        rows = slice(step * len(agents), (step + 1) * len(agents))
        obs = np.stack([observations[a] for a in agents])
        executor.follow[:], executor.circle_sign[:] = controller.follow, controller.circle_sign
        executor.previous[:] = demonstrations.previous[rows]
        own = controller.act(observations)
        wheels = np.stack([own[a] for a in agents])
        assert np.array_equal(obs, demonstrations.observations[rows])
        assert np.array_equal(wheels, demonstrations.wheels[rows])
        replay = executor(obs, demonstrations.primitives[rows])
        same.append(np.all(replay == wheels, axis=1))
        leds_same.append(np.argmax(replay[:, 2:], axis=1) == np.argmax(wheels[:, 2:], axis=1))
        kinds.append(np.where(controller.behaviour == FINISHED, -1, demonstrations.primitives[rows]))
        observations, *_ = env.step(own)
    same, leds_same, kinds = np.concatenate(same), np.concatenate(leds_same), np.concatenate(kinds)
    assert len(kinds) == len(demonstrations)
    for primitive in (Primitive.OUTWARD, Primitive.HOMEWARD, Primitive.HOLD):
        rows = kinds == primitive
        assert rows.sum() > 50, primitive
        assert same[rows].mean() >= 0.98, (primitive, same[rows].mean())
    assert same[kinds == Primitive.SEARCH].mean() >= 0.9
    assert leds_same.mean() >= 0.998  # a HOLD that starts takes the nearest chain colour, the controller its own


def test_labels_follow_the_mapping_table():
    behaviour = np.array([SEARCH, EXPLORE, EXPLORE, EXPLORE, EXPLORE, CHAIN, FINISHED])
    homeward = np.array([False, False, False, True, True, False, False])
    sees_prey = np.array([True, False, True, False, True, True, True])
    assert primitive_labels(behaviour, homeward, sees_prey).tolist() == [
        Primitive.SEARCH, Primitive.OUTWARD, Primitive.APPROACH_PREY, Primitive.HOMEWARD, Primitive.HOMEWARD,
        Primitive.HOLD, Primitive.HOLD]


def test_sync_puts_the_controller_in_the_state_of_the_learners_previous_primitive():
    env = chainenv.parallel_env(n_robots=6)
    controller = ChainController(layout=env.layout)
    controller.reset(env.possible_agents, seed=0)
    controller.behaviour[:] = [CHAIN, FINISHED, EXPLORE, SEARCH, CHAIN, EXPLORE]
    controller.follow[:] = [1, 2, 3, 0, 1, 2]
    previous = np.array([Primitive.SEARCH, Primitive.HOLD, Primitive.HOMEWARD, Primitive.HOLD, -1,
                         Primitive.APPROACH_PREY])
    sync_controller(controller, previous, follow=np.array([2, 3, 1, 2, 3, 0]))
    assert controller.behaviour.tolist() == [SEARCH, FINISHED, EXPLORE, CHAIN, CHAIN, EXPLORE]
    assert controller.homeward.tolist() == [False, False, True, False, False, False]
    assert controller.follow.tolist() == [2, 3, 1, 2, 1, 2]  # -1 and an executor colour of 0 keep the controller's
    # a learner that reads the chain flags says which of its HOLDs are finished (hold_memory state 2)
    sync_controller(controller, previous, follow=np.array([2, 3, 1, 2, 3, 0]),
                    hold_state=np.array([0, 1, 0, 2, 0, 0], dtype=np.int8))
    assert controller.behaviour.tolist() == [SEARCH, CHAIN, EXPLORE, FINISHED, CHAIN, EXPLORE]


def test_learner_driven_recording_is_labelled_from_the_learners_state_and_saves_round_trip(tmp_path):
    """DAgger's data: an (untrained) clone drives; each row's previous primitive is the learner's own choice, and a
    robot whose previous primitive was SEARCH and that sees a chain colour is labelled as the controller's searcher
    would go on: explore (outward, or the prey approach)."""
    pytest.importorskip("stable_baselines3", reason="a learner needs the `train` extra")
    from policies.learned import LearnedPolicy
    from training.imitation import make_model

    env = chainenv.parallel_env(n_robots=6, prey_distance=0.6)
    card = ModelCard.for_layout(env.layout, "behaviours", previous_primitive=True, schema_params="controller")
    learner = LearnedPolicy(make_model(card, net_arch=(8,), seed=1), card, deterministic=False)
    data = record(6, 0.6, [0, 1], 30.0, learner=learner)
    assert len(data) == 2 * 6 * 250 and set(data.episode.tolist()) == {0, 1}
    first_steps = np.r_[0:6, 1500:1506]  # the rows of each episode's first step
    assert (data.previous[first_steps] == -1).all() and (np.delete(data.previous, first_steps) >= 0).all()
    valid = [env.layout.blobs(colour).start + BLOB_VALID for colour in ("blue", "green", "yellow")]
    chain_seen = data.observations[:, valid].max(axis=1) > 0.5
    searched = (data.previous == Primitive.SEARCH) & chain_seen
    assert searched.sum() > 10
    assert np.isin(data.primitives[searched], (Primitive.OUTWARD, Primitive.APPROACH_PREY)).all()
    data.save(tmp_path / "d.npz")
    loaded = Demonstrations.load(tmp_path / "d.npz")
    assert all(np.array_equal(getattr(loaded, name), getattr(data, name)) for name in vars(data))


def test_a_wheels_level_learner_drives_and_the_controller_labels_from_its_own_memory():
    """DAgger at the wheels level: an (untrained) wheels clone's actions drive the env, so the episode is not the
    controller's own; every row's label is what a controller given the recorded observations in order decides."""
    pytest.importorskip("stable_baselines3", reason="a learner needs the `train` extra")
    from policies.learned import LearnedPolicy
    from training.imitation import make_model

    env = chainenv.parallel_env(n_robots=6, prey_distance=0.6)
    card = ModelCard.for_layout(env.layout, "wheels")
    learner = LearnedPolicy(make_model(card, net_arch=(8,), seed=1), card, deterministic=True)
    data = record(6, 0.6, [0], 30.0, learner=learner)
    own = record(6, 0.6, [0], 30.0)
    assert len(data) == len(own) == 6 * 250
    assert not np.array_equal(data.observations, own.observations), "the learner drove"
    controller = ChainController(layout=env.layout)
    controller.reset(env.possible_agents, seed=default_policy_seed(0))
    for step in range(250):
        rows = slice(step * 6, (step + 1) * 6)
        actions = controller.act(dict(zip(env.possible_agents, data.observations[rows])))
        assert np.array_equal(np.stack([actions[a] for a in env.possible_agents]), data.wheels[rows]), step


@pytest.mark.parametrize("field, value, message", [("seeds", [], "seeds"), ("time_limit", 0.0, "time_limit")])
def test_record_refuses_bad_input(field, value, message):
    arguments = {"seeds": [0], "time_limit": 10.0, field: value}
    with pytest.raises(ValueError, match=message):
        record(3, 0.6, **arguments)


def test_the_explore_motion_is_named_on_the_executor_and_the_card():
    env = chainenv.parallel_env(n_robots=2, prey_distance=None)
    with pytest.raises(ValueError, match="explore 'circle' is not one of"):
        BehaviourExecutor(env.layout, explore="circle")
    with pytest.raises(ValueError, match="model card explore 'circle'"):
        ModelCard.for_layout(env.layout, "behaviours", explore="circle")
    assert ModelCard.for_layout(env.layout, "behaviours").explore == "orbit", "what the shipped models were made with"
