"""Measures on hand-placed worlds (SPEC 6): the exploration grid counts known discs, the longest chain of a placed
chain."""

import math

import numpy as np
import pytest

from chainenv import Led, analyse_chains
from conftest import placed_state
from evaluation.measures import ExplorationGrid, behaviour_counts, chain_measures

G, Y, B, OFF = Led.GREEN, Led.YELLOW, Led.BLUE, Led.OFF
RED = 0.8  # conftest's red range


def explored_after(state):
    grid = ExplorationGrid(state.config)
    grid.update(state)
    return grid


@pytest.mark.parametrize("centre", [(0.0, 0.0), (1.013, -0.377), (-0.52, 0.61)])
def test_a_lit_robot_explores_its_red_disc(centre):
    grid = explored_after(placed_state([centre], leds=[G]))
    disc = math.pi * RED**2
    perimeter_band = 2 * math.pi * RED * grid.cell_size * math.sqrt(2)  # cells the circle cuts
    assert abs(grid.explored_area - disc) <= perimeter_band
    assert abs(grid.explored_area - disc) < 0.02 * disc
    assert grid.rate == pytest.approx(grid.explored_area / 25.0)


def test_cells_are_exactly_those_whose_centres_lie_in_the_disc():
    state = placed_state([(0.31, -0.27)], leds=[Y])
    grid = explored_after(state)
    cx, cy = np.meshgrid(-2.5 + (np.arange(100) + 0.5) * 0.05, -2.5 + (np.arange(100) + 0.5) * 0.05, indexing="ij")
    expected = (cx - 0.31) ** 2 + (cy + 0.27) ** 2 <= RED**2
    assert np.array_equal(grid.explored, expected)


def test_a_disc_at_the_wall_counts_only_the_arena_part():
    grid = explored_after(placed_state([(2.44, 2.44)], leds=[B]))
    quarter = math.pi * RED**2 / 4  # the robot sits almost in the corner
    assert grid.explored_area == pytest.approx(quarter + RED * 0.06 * 2, rel=0.1)


def test_unlit_robots_explore_nothing_and_marks_accumulate():
    grid = explored_after(placed_state([(0.0, 0.0), (1.5, 1.5)], leds=[OFF, OFF]))
    assert grid.explored_area == 0.0
    grid.update(placed_state([(-1.5, 0.0), (1.5, 0.0)], leds=[G, OFF]))
    one = grid.explored_area
    grid.update(placed_state([(-1.5, 0.0), (1.5, 0.0)], leds=[OFF, G]))
    assert grid.explored_area == pytest.approx(2 * one)  # disjoint discs, the first stays explored


def test_overlapping_discs_in_one_step_are_not_undone():
    both = explored_after(placed_state([(0.0, 0.0), (0.4, 0.0)], leds=[G, Y]))
    first = explored_after(placed_state([(0.0, 0.0), (0.4, 0.0)], leds=[G, OFF]))
    second = explored_after(placed_state([(0.0, 0.0), (0.4, 0.0)], leds=[OFF, Y]))
    assert np.array_equal(both.explored, first.explored | second.explored)


def test_a_larger_range_than_the_config_allows_is_still_covered():
    state = placed_state([(0.0, 0.0)], leds=[G], ranges=(1.5, 0.5, 0.5, 0.5))
    assert explored_after(state).explored_area == pytest.approx(math.pi * 1.5**2, rel=0.01)


def test_longest_chain_of_a_placed_chain():
    positions = [(0.3, 0.0), (0.6, 0.0), (0.9, 0.0), (1.2, 0.0), (0.0, 0.3), (-1.5, -1.5)]
    state = placed_state(positions, leds=[G, Y, B, G, G, Y])
    measures = chain_measures(analyse_chains(state))
    assert measures.robots == 4
    assert measures.reach == pytest.approx(1.2)
    assert measures.n_chains == 2  # robots 0 and 4 both start a chain at the nest


def test_no_chain_without_a_green_robot_near_the_nest():
    measures = chain_measures(analyse_chains(placed_state([(0.3, 0.0), (0.6, 0.0)], leds=[Y, B])))
    assert (measures.robots, measures.reach, measures.n_chains) == (0, 0.0, 0)


def test_behaviour_counts():
    assert behaviour_counts(np.array([0, 2, 2, 3, 1, 2])) == (1, 1, 3, 1)
    assert behaviour_counts(None) is None
    with pytest.raises(ValueError, match="0..3"):
        behaviour_counts(np.array([0, 4]))


def _hold_times(has_path, tolerated_break, config):
    from evaluation.measures import TolerantHold

    hold = TolerantHold(config, tolerated_break)
    for step, flag in enumerate(has_path):
        hold.update(round(step * config.control_dt, 9), flag)
    return hold.completion_time


def test_the_tolerant_hold_ignores_breaks_up_to_its_limit_and_no_longer():
    import chainenv

    config = chainenv.make_config(success_hold_time=1.2)  # 10 control steps
    path = [False] * 3 + [True] * 6 + [False] * 8 + [True] * 6  # held 6 steps, 8 steps (0.96 s) gone, 6 more
    assert _hold_times(path, 0.0, config) is None, "the strict test needs 10 steps without a break"
    assert _hold_times(path, 1.0, config) == pytest.approx(3 * 0.12), "a 0.96 s break is ignored"
    longer = [False] * 3 + [True] * 6 + [False] * 9 + [True] * 12  # 9 steps (1.08 s) gone: the hold restarts
    assert _hold_times(longer, 1.0, config) == pytest.approx(18 * 0.12)
    assert _hold_times([True] * 11, 0.0, config) == 0.0


def test_a_trial_records_the_tolerant_test_beside_the_strict_one():
    from evaluation import PolicySpec, Setup, run_trial

    result = run_trial(PolicySpec("reference"), Setup(10, 0.6), seed=1, time_limit=600.0)
    assert result.success and result.tolerant_success
    assert result.tolerant_completion_time <= result.completion_time
