"""Model files, beyond tests/test_training_learned.py (another layout, a file cut in half, no card): model zips damaged
at random points, files that are not SB3 models, and damaged model cards each give one clear error naming the file."""

from __future__ import annotations

import random
import warnings
import zipfile

import pytest

pytest.importorskip("stable_baselines3", reason="model files need the `train` extra (stable-baselines3)")

from stable_baselines3 import PPO  # noqa: E402

import chainenv  # noqa: E402
from policies.learned import CARD_ATTRIBUTE, LearnedPolicy, ModelCard, attach_card  # noqa: E402
from training.vec_env import ParallelVecEnv  # noqa: E402

DAMAGE_TRIES = 30


@pytest.fixture(scope="module")
def model_zip(tmp_path_factory):
    """An untrained wheel-level PPO model for 2 robots, saved with its card."""
    path = tmp_path_factory.mktemp("model") / "m.zip"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        venv = ParallelVecEnv(lambda: chainenv.parallel_env(n_robots=2, prey_distance=0.6))
        model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, seed=0, device="cpu")
        attach_card(model, ModelCard.for_layout(venv.get_attr("layout", indices=0)[0], "wheels"))
        model.save(path)
    return path


def test_model_zips_damaged_at_random_points_are_refused_or_still_act(model_zip, tmp_path):
    whole = model_zip.read_bytes()
    env = chainenv.parallel_env(n_robots=2, prey_distance=0.6)
    rng = random.Random(6)
    outcomes = {"ValueError": 0, "loaded": 0}
    for attempt in range(DAMAGE_TRIES):
        data = bytearray(whole)
        if attempt % 3 == 0:  # truncated anywhere, the empty file included
            data = data[: rng.randrange(0, len(whole))]
        else:  # 64 random bytes anywhere
            start = rng.randrange(0, len(whole) - 64)
            data[start:start + 64] = bytes(rng.randrange(256) for _ in range(64))
        damaged = tmp_path / f"damaged{attempt}.zip"
        damaged.write_bytes(bytes(data))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                policy = LearnedPolicy.load(damaged, layout=env.layout)
        except ValueError as error:
            assert str(damaged) in str(error)
            outcomes["ValueError"] += 1
            continue
        observations, _ = env.reset(seed=0)  # damage the loader never reads (zip CRCs guard what it does)
        policy.reset(env.agents)
        env.step(policy.act(observations))
        outcomes["loaded"] += 1
    print(f"\ndamaged model zips: {outcomes}")
    assert outcomes["ValueError"] >= DAMAGE_TRIES * 3 // 4, outcomes


def test_files_that_are_not_models_are_refused_by_name(tmp_path):
    (tmp_path / "empty.zip").write_bytes(b"")
    with zipfile.ZipFile(tmp_path / "other.zip", "w") as archive:
        archive.writestr("hello.txt", "not a model")
    (tmp_path / "folder.zip").mkdir()
    for name in ("empty.zip", "other.zip"):
        with pytest.raises(ValueError, match=f"{name} is not a readable SB3 model zip"):
            LearnedPolicy.load(tmp_path / name)
    with pytest.raises(FileNotFoundError, match="folder.zip"):
        LearnedPolicy.load(tmp_path / "folder.zip")


def resaved_with_card(model_zip, path, card):
    model = PPO.load(model_zip, device="cpu")
    setattr(model, CARD_ATTRIBUTE, card)
    model.save(path)
    return path


CARD = {"action_level": "wheels", "ir_count": 15, "blobs_per_colour": 4}


@pytest.mark.parametrize("card, words", [
    ({**CARD, "action_level": "fly"}, "'fly' is not one of"),
    ({**CARD, "action_level": "behaviours"}, "does not fit action level 'behaviours'"),
    ({**CARD, "extra": 1}, "extra"),
    ({"action_level": "wheels", "ir_count": 15}, "blobs_per_colour"),
    ({**CARD, "ir_count": "15"}, "ir_count"),
])
def test_a_damaged_model_card_is_one_value_error(model_zip, tmp_path, card, words):
    path = resaved_with_card(model_zip, tmp_path / "card.zip", card)
    with pytest.raises(ValueError, match=words):
        LearnedPolicy.load(path)
