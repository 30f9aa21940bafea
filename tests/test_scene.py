"""Hand-placed scenes are checked against the config (chainenv/scene.py): a placed start is one the env could draw."""

import numpy as np
import pytest

import chainenv
from chainenv import Scene

RANGES = [0.8, 0.5, 0.5, 0.5]  # red, blue, green, yellow: inside the default draw bounds


def reset_with(scene, **fields):
    env = chainenv.parallel_env(**{"n_robots": 2, "prey_distance": 0.6, **fields})
    return env.reset(seed=0, options={"scene": scene})


def two_robots(positions, prey=(0.6, 0.0), ranges=None):
    return Scene(positions=np.array(positions, dtype=float), headings=np.zeros(2),
                 prey=None if prey is None else np.array(prey), ranges=None if ranges is None else np.array(ranges))


@pytest.mark.parametrize("positions, words", [
    ([[9.0, 9.0], [-1.0, -1.0]], "scene positions: robot 0 at [9.0, 9.0] is not fully inside the 5 m arena"),
    ([[-1.0, -1.0], [2.45, 0.0]], "scene positions: robot 1 at [2.45, 0.0] is not fully inside"),  # wall overlap
    ([[0.1, 0.0], [-1.0, -1.0]], "robot 0 at [0.1, 0.0] overlaps the nest"),
    ([[-1.0, -1.0], [0.65, 0.05]], "robot 1 at [0.65, 0.05] overlaps the prey"),
    ([[-1.0, -1.0], [-1.05, -1.0]], "scene positions: robots 0 and 1 overlap"),
])
def test_robots_outside_the_arena_or_overlapping_are_refused(positions, words):
    with pytest.raises(ValueError) as err:
        reset_with(two_robots(positions))
    assert words in str(err.value)


def test_prey_given_without_a_prey_in_the_config_is_refused_before_the_reward_runs():
    scene = two_robots([[0.3, 0.0], [-1.0, -1.0]])
    with pytest.raises(ValueError, match=r"scene prey: the config has prey_distance = None"):
        reset_with(scene, prey_distance=None, reward="shaped")  # was a TypeError deep in reward.py


@pytest.mark.parametrize("prey, fields, words", [
    (None, {}, "scene prey: missing; the config has a prey at prey_distance = 0.6"),
    ((0.0, 0.9), {}, "lies 0.9 m from the nest, but the config has prey_distance = 0.6"),
    ((2.45, 0.0), dict(prey_distance=2.45), "scene prey: [2.45, 0.0] is not fully inside the 5 m arena"),
    ((np.nan, 0.0), {}, "scene prey: expected a finite array of shape (2,)"),
    ((0.6, 0.0, 0.0), {}, "scene prey: expected a finite array of shape (2,), got shape (3,)"),
])
def test_bad_prey_is_refused_by_name(prey, fields, words):
    scene = two_robots([[-1.0, -1.0], [-1.5, -1.0]], prey=prey)
    with pytest.raises(ValueError) as err:
        reset_with(scene, **fields)
    assert words in str(err.value)


@pytest.mark.parametrize("column, value, words", [
    (0, 0.95, "robot 1's red range 0.95 lies outside the config's [0.7, 0.9] (red_range_min/max)"),
    (2, 0.2, "robot 1's green range 0.2 lies outside the config's [0.35, 0.6] (led_range_min/max)"),
])
def test_ranges_outside_the_config_bounds_are_refused(column, value, words):
    ranges = np.tile(RANGES, (2, 1))
    ranges[1, column] = value
    with pytest.raises(ValueError) as err:
        reset_with(two_robots([[-1.0, -1.0], [-1.5, -1.0]], ranges=ranges))
    assert words in str(err.value)


def test_touching_placements_on_the_limits_are_accepted():
    c = chainenv.ChainEnvConfig()
    r = c.robot_radius
    corner = c.half_size - r
    positions = [[corner, corner], [corner - 2 * r, corner]]  # in the corner, touching each other
    _, infos = reset_with(two_robots(positions, ranges=[[0.7, 0.35, 0.6, 0.35], [0.9, 0.6, 0.35, 0.6]]))
    assert infos["robot_0"]["time"] == 0.0
    touching_nest = [[c.nest_radius + r, 0.0], [-1.0, -1.0]]
    reset_with(two_robots(touching_nest, prey=(0.0, 0.6)))
    reset_with(two_robots([[-1.0, -1.0], [-1.5, -1.0]], prey=None), prey_distance=None)


def test_a_valid_scene_starts_where_it_was_placed():
    scene = two_robots([[0.3, 0.0], [-1.0, 0.5]], ranges=np.tile(RANGES, (2, 1)))
    env = chainenv.parallel_env(n_robots=2, prey_distance=0.6)
    env.reset(seed=0, options={"scene": scene})
    assert np.array_equal(env.world_state.positions, scene.positions)
    assert np.array_equal(env.world_state.prey, scene.prey)
    assert np.array_equal(env.world_state.ranges, scene.ranges)
