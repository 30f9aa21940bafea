"""The config refuses every invalid value, naming the field and the value."""

import pytest

import chainenv
from chainenv import ChainEnvConfig, make_config


def test_defaults_are_the_papers_setup():
    c = ChainEnvConfig()
    assert (c.n_robots, c.prey_distance, c.arena_size, c.control_dt) == (10, 1.8, 5.0, 0.12)
    assert c.max_cycles == 83334 and c.success_hold_time == 100.0
    assert (c.red_range_min, c.red_range_max, c.led_range_min, c.led_range_max) == (0.70, 0.90, 0.35, 0.60)
    assert c.ir_count == 15


@pytest.mark.parametrize("field, value, words", [
    ("n_robots", 0, "must be >= 1"),
    ("n_robots", 2.5, "expected int"),
    ("n_robots", True, "expected int"),
    ("n_robots", 5000, "30 %"),
    ("prey_distance", 3.5, "does not fit"),
    ("prey_distance", 0.1, "overlap the nest"),
    ("prey_distance", float("nan"), "finite"),
    ("prey_distance", "far", "expected float"),
    ("ir_range", -0.1, "must be > 0"),
    ("ir_noise", -1.0, "must be >= 0"),
    ("red_range_max", 0.5, "must be >= red_range_min"),
    ("led_range_min", 0.0, "must be > 0"),
    ("shaping_gamma", 1.5, "[0, 1]"),
    ("reward", "dense", "must be one of"),
    ("control_dt", 0, "must be > 0"),
    ("max_cycles", -5, "must be > 0"),
])
def test_invalid_value_names_field_and_value(field, value, words):
    with pytest.raises(ValueError) as err:
        make_config(**{field: value})
    assert repr(field) in str(err.value) and words in str(err.value)


def test_prey_distance_three_fits_only_towards_corners():
    make_config(prey_distance=3.0)  # fits diagonally
    with pytest.raises(ValueError, match="prey_distance"):
        make_config(prey_distance=3.4)


def test_unknown_keyword_names_nearest_field():
    with pytest.raises(ValueError, match="'n_robot'.*did you mean 'n_robots'"):
        chainenv.parallel_env(n_robot=10)


def test_config_is_frozen_and_replace_validates():
    c = ChainEnvConfig()
    with pytest.raises(AttributeError):
        c.n_robots = 3
    assert c.replace(n_robots=3).n_robots == 3
    with pytest.raises(ValueError, match="n_robots"):
        c.replace(n_robots=-1)


def test_env_takes_config_whole_or_by_field():
    whole = chainenv.parallel_env(config=make_config(n_robots=4, prey_distance=1.2))
    fields = chainenv.parallel_env(n_robots=4, prey_distance=1.2)
    assert whole.config == fields.config
    assert chainenv.parallel_env(config=make_config(n_robots=4), n_robots=6).config.n_robots == 6
