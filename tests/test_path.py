"""The path test on hand-placed chains (SPEC 4) and the longest nest-rooted chain (SPEC 6)."""

import numpy as np
import pytest

from chainenv import Led, analyse_chains, find_path
from conftest import placed_state

G, Y, B, OFF = Led.GREEN, Led.YELLOW, Led.BLUE, Led.OFF


def line(n, spacing=0.3):
    return [[spacing * (i + 1), 0.0] for i in range(n)]


def test_correct_colours_and_spacing_give_a_path():
    state = placed_state(line(3), leds=[G, Y, B], prey=(1.2, 0.0))
    assert find_path(state) == (0, 1, 2)


def test_path_robots_may_be_listed_in_any_order():
    state = placed_state([[0.9, 0.0], [0.3, 0.0], [0.6, 0.0]], leds=[B, G, Y], prey=(1.2, 0.0))
    assert find_path(state) == (1, 2, 0)


def test_one_robot_forms_a_path_at_d_06():
    assert find_path(placed_state([[0.3, 0.0]], leds=[G], prey=(0.6, 0.0))) == (0,)


@pytest.mark.parametrize("leds", [[G, B, B], [G, Y, G], [Y, G, B], [G, Y, OFF], [B, Y, B]])
def test_a_wrong_colour_breaks_the_path(leds):
    assert find_path(placed_state(line(3), leds=leds, prey=(1.2, 0.0))) is None


def test_a_gap_beyond_range_breaks_the_path():
    state = placed_state(line(3, spacing=0.55), leds=[G, Y, B], prey=(1.65 + 0.25, 0.0))
    assert find_path(state) is None  # ranges are 0.5 m
    near = placed_state(line(3, spacing=0.45), leds=[G, Y, B], prey=(1.35 + 0.25, 0.0))
    assert find_path(near) == (0, 1, 2)


def test_visibility_must_be_mutual():
    state = placed_state(line(2, spacing=0.45), leds=[G, Y], prey=(0.9 + 0.25, 0.0))
    assert find_path(state) == (0, 1)
    ranges = np.array(state.ranges)
    ranges[1, Led.GREEN] = 0.40  # robot 1 can no longer see robot 0's green
    from chainenv import make_state
    one_way = make_state(state.config, state.positions, state.headings, state.leds, ranges, state.prey)
    assert find_path(one_way) is None


def test_first_robot_must_be_within_its_blue_range_of_the_nest():
    state = placed_state([[0.55, 0.0]], leds=[G], prey=(0.55 + 0.3, 0.0))
    assert find_path(state) is None


def test_last_robot_farther_than_030_from_the_prey_gives_no_path():
    # centre gap 0.47 -> surface gap 0.31
    assert find_path(placed_state(line(3), leds=[G, Y, B], prey=(0.9 + 0.47, 0.0))) is None
    assert find_path(placed_state(line(3), leds=[G, Y, B], prey=(0.9 + 0.45, 0.0))) == (0, 1, 2)


def test_longest_chain_without_prey():
    positions = line(4) + [[-0.3, 0.0], [0.0, 1.5]]
    state = placed_state(positions, leds=[G, Y, B, G, G, Y])
    analysis = analyse_chains(state)
    assert analysis.path is None
    assert analysis.longest_chain == (0, 1, 2, 3)
    assert analysis.longest_chain_reach == pytest.approx(1.2)
    assert analysis.depths.tolist() == [1, 2, 3, 4, 1, 0]
    assert analysis.n_chains == 2


def test_shortest_path_is_chosen_when_chains_branch():
    positions = line(3) + [[0.9, 0.3], [1.05, 0.45]]
    state = placed_state(positions, leds=[G, Y, B, B, G], prey=(1.2, 0.0))
    assert find_path(state) == (0, 1, 2)
