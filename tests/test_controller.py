"""The reference controller: each Fig. 4 transition on hand-placed scenes, and paths end to end."""

from pathlib import Path

import numpy as np
import pytest

import chainenv
from chainenv import Led, Scene, make_action
from chainenv.sensors import observe
from conftest import placed_state
from policies import Behaviour, ChainController

POLICIES = Path(__file__).resolve().parents[1] / "policies"  # the sources, wherever pytest runs from
NO_NOISE = dict(ir_noise=0.0, camera_bearing_noise=0.0, camera_distance_noise=0.0)


def observations(state, seed=0):
    obs = observe(state, np.random.default_rng(seed))
    return {f"robot_{i}": obs[i] for i in range(state.n_robots)}


def robot_0_sees(state):
    """The observation of robot 0 alone: a one-robot controller acting in a scene of other, passive robots."""
    return {"robot_0": observations(state)["robot_0"]}


def controller(n, p_join=0.0, p_leave=0.0):
    c = ChainController(p_join, p_leave, seed=0)
    c.reset([f"robot_{i}" for i in range(n)], seed=0)
    return c


def led_of(action):
    return int(np.argmax(action[2:]))


def test_searcher_that_sees_blue_becomes_explorer_and_ignores_the_prey():
    c = controller(2)
    state = placed_state([[0.4, 0.0], [-1.0, 1.5]], prey=(-1.0, 1.0), **NO_NOISE)  # robot 1 sees only the prey
    c.act(observations(state))
    assert c.behaviours.tolist() == [Behaviour.EXPLORE, Behaviour.SEARCH]


def test_explorer_at_a_tail_joins_with_certainty_and_shows_the_next_colour():
    c = controller(1, p_join=1.0)
    state = placed_state([[0.3, 0.0]], **NO_NOISE)  # only the nest in view: the tail of an empty chain
    c.act(observations(state))
    assert c.behaviours[0] == Behaviour.EXPLORE
    actions = c.act(observations(state))
    assert c.behaviours[0] == Behaviour.CHAIN
    assert led_of(actions["robot_0"]) == Led.GREEN


def test_explorer_joins_behind_a_yellow_tail_with_blue():
    c = controller(1, p_join=1.0)
    # robot 0 next to a yellow tail member far from the nest: it sees only that member
    state = placed_state([[1.3, 0.0], [1.0, 0.0]], leds=[Led.OFF, Led.YELLOW], **NO_NOISE)
    obs = robot_0_sees(state)
    c.act(obs)
    actions = c.act(obs)
    assert c.behaviours[0] == Behaviour.CHAIN and led_of(actions["robot_0"]) == Led.BLUE


def test_explorer_seeing_two_members_is_not_at_a_tail():
    c = controller(1, p_join=1.0)
    state = placed_state([[0.3, 0.0], [0.3, 0.3]], leds=[Led.OFF, Led.GREEN], **NO_NOISE)
    obs = robot_0_sees(state)
    for _ in range(5):
        c.act(obs)
    assert c.behaviours[0] == Behaviour.EXPLORE


def test_tail_member_leaves_with_certainty_and_goes_home():
    c = controller(1, p_join=1.0, p_leave=1.0)
    state = placed_state([[0.3, 0.0]], **NO_NOISE)
    obs = observations(state)
    c.act(obs)
    c.act(obs)
    assert c.behaviours[0] == Behaviour.CHAIN
    actions = c.act(obs)
    assert c.behaviours[0] == Behaviour.EXPLORE and c.homeward[0]
    assert led_of(actions["robot_0"]) == Led.OFF


def test_member_with_a_successor_is_not_a_tail_and_stays():
    c = controller(1, p_join=1.0, p_leave=1.0)
    alone = placed_state([[0.3, 0.0]], **NO_NOISE)
    c.act(observations(alone))
    c.act(observations(alone))
    with_successor = placed_state([[0.3, 0.0], [0.6, 0.0]], leds=[Led.GREEN, Led.YELLOW], **NO_NOISE)
    for _ in range(10):
        c.act(robot_0_sees(with_successor))
    assert c.behaviours[0] == Behaviour.CHAIN


def test_member_whose_previous_neighbour_is_removed_searches_again():
    c = controller(1, p_join=1.0)
    # robot 0 joins behind a green member (it sees the green robot and not the nest)
    scene = placed_state([[0.9, 0.0], [0.6, 0.0]], leds=[Led.OFF, Led.GREEN], **NO_NOISE)
    obs = robot_0_sees(scene)
    c.act(obs)
    actions = c.act(obs)
    assert c.behaviours[0] == Behaviour.CHAIN and led_of(actions["robot_0"]) == Led.YELLOW
    gone = placed_state([[0.9, 0.0], [-2.0, -2.0]], leds=[Led.YELLOW, Led.OFF], **NO_NOISE)
    c.act(robot_0_sees(gone))
    assert c.behaviours[0] == Behaviour.SEARCH


def test_explorer_that_sees_the_prey_closer_than_030_finishes():
    c = controller(1)
    state = placed_state([[0.35, 0.0]], prey=(0.6, 0.0), **NO_NOISE)  # prey centre 0.25 m away, nest in view
    obs = observations(state)
    c.act(obs)
    actions = c.act(obs)
    assert c.behaviours[0] == Behaviour.FINISHED
    assert led_of(actions["robot_0"]) == Led.GREEN  # the colour after the nest's blue


def explorer(homeward, use_kernels, **params):
    """A one-robot controller whose robot explores along a green member, outward or homeward."""
    c = ChainController(0.0, 0.0, seed=0, use_kernels=use_kernels, **params)
    c.reset(["robot_0"], seed=0)
    c.behaviour[:] = Behaviour.EXPLORE
    c.follow[:] = Led.GREEN
    c.homeward[:] = homeward
    c.circle_sign[:] = 1.0  # counter-clockwise round the member
    return c


def beside_green_member(prey=None):
    """Robot 0 at 0.28 m from a green member, far from the nest, facing -y (its orbit: ahead, the prey on the line
    beyond: to its left)."""
    return robot_0_sees(placed_state([[1.28, 0.0], [1.0, 0.0]], leds=[Led.OFF, Led.GREEN], prey=prey,
                                     headings=[-np.pi / 2, 0.0], **NO_NOISE))


@pytest.mark.parametrize("use_kernels", [True, False])
def test_an_explorer_that_left_a_chain_moves_back_to_the_nest_past_a_prey_in_view(use_kernels):
    # paper 4: "In case a robot becomes an explorer by leaving a chain, it moves back to the nest"
    with_prey, no_prey = beside_green_member(prey=(1.65, 0.0)), beside_green_member()  # 0.37 m: no finish
    for is_homeward in (False, True):
        # the member at 0.28 m is nearer than prey_join_distance: no Explore -> Chain (ii), only the motion differs
        moves = [explorer(is_homeward, use_kernels, prey_join_distance=0.3).act(obs)["robot_0"]
                 for obs in (with_prey, no_prey)]
        assert np.array_equal(*moves) == is_homeward, "only an outward explorer turns to the prey"


@pytest.mark.parametrize("use_kernels", [True, False])
def test_every_explorer_finishes_next_to_the_prey(use_kernels):
    # Fig. 4, Explore -> Finished "if the prey is detected at a distance of less than 30 cm", whichever way it goes
    near = beside_green_member(prey=(1.5, 0.0))  # prey centre 0.22 m away
    for is_homeward in (False, True):
        c = explorer(is_homeward, use_kernels)
        assert led_of(c.act(near)["robot_0"]) == Led.YELLOW and c.behaviours[0] == Behaviour.FINISHED


def test_misaligned_member_aligns_and_the_angle_grows():
    # nest, robot 0 (green) at 0.3 m, robot 1 (yellow) bent back at 90 degrees: robot 0 must open the angle
    positions = np.array([[0.3, 0.0], [0.35, 0.3]])  # 99.5 degrees at robot 0; robot 1 cannot see the nest
    env = chainenv.parallel_env(n_robots=2, prey_distance=None, **NO_NOISE)
    ranges = np.tile([0.8, 0.4, 0.5, 0.5], (2, 1))
    obs, _ = env.reset(seed=0, options={"scene": Scene(positions=positions, headings=np.zeros(2), ranges=ranges)})
    obs, *_ = env.step({"robot_0": make_action(0, 0, "green"), "robot_1": make_action(0, 0, "yellow")})
    c = controller(2)
    c.behaviour[:] = Behaviour.CHAIN  # as if both had joined: robot 0 behind the nest, robot 1 behind robot 0
    c.follow[:] = [Led.BLUE, Led.GREEN]

    def angle_at_robot_0():
        p = env.world_state.positions
        a, b = -p[0], p[1] - p[0]
        return np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))

    before = angle_at_robot_0()
    for _ in range(60):
        obs, *_ = env.step(c.act(obs))
    assert before == pytest.approx(99.5, abs=0.1)
    assert angle_at_robot_0() > before + 20
    assert c.behaviours.tolist() == [Behaviour.CHAIN, Behaviour.CHAIN]


def run_until_success(n, d, seed, time_limit, **fields):
    env = chainenv.parallel_env(n_robots=n, prey_distance=d, max_cycles=int(time_limit / 0.12), **fields)
    c = ChainController(0.125, 0.004, layout=env.layout)
    obs, _ = env.reset(seed=seed)
    c.reset(env.agents, seed=seed)
    terminated = {}
    while env.agents:
        obs, _, terminated, _, infos = env.step(c.act(obs))
    return env, c, obs, bool(terminated.get("robot_0"))


def test_five_robots_form_a_path_at_d_06_for_most_seeds():
    successes = [run_until_success(5, 0.6, seed, 2000)[3] for seed in range(5)]
    assert sum(successes) >= 4, successes


def test_a_finished_chain_does_not_decompose():
    # success_hold_time is set beyond the run, so the episode goes on after the path formed
    env = chainenv.parallel_env(n_robots=5, prey_distance=0.6, success_hold_time=1e6, max_cycles=20000)
    c = ChainController(0.125, 0.004, layout=env.layout)
    obs, _ = env.reset(seed=1)
    c.reset(env.agents, seed=1)
    steps = 0
    while not (env.chain_analysis.has_path and (c.behaviours == Behaviour.FINISHED).any()):
        obs, *_ = env.step(c.act(obs))
        steps += 1
        assert steps < 15000, "no finished path formed"
    held = 0
    for _ in range(1000):
        obs, *_ = env.step(c.act(obs))
        held += env.chain_analysis.has_path
    assert held == 1000


def test_controller_reads_only_observations():
    files = [p for p in POLICIES.glob("*.py") if p.name != "run.py"]
    assert {"controller.py", "controller_kernels.py", "perception.py", "schemas.py"} <= {p.name for p in files}
    source = "\n".join(p.read_text() for p in files)
    for forbidden in ("world_state", "unwrapped", "chain_analysis", "chainenv.world", "chainenv.path"):
        assert forbidden not in source, forbidden
    # it acts on a plain dict of arrays, with no env anywhere
    c = controller(3)
    state = placed_state([[0.3, 0.0], [1.0, 1.0], [-1.0, 0.5]])
    actions = c.act({k: v.copy() for k, v in observations(state).items()})
    assert set(actions) == {"robot_0", "robot_1", "robot_2"}
    assert all(a.shape == (6,) and np.all(np.abs(a) <= 1) for a in actions.values())


def test_controller_is_reproducible_and_vectorised_over_robots():
    env_a, c_a, obs_a, _ = run_until_success(5, 1.2, 3, 200)
    env_b, c_b, obs_b, _ = run_until_success(5, 1.2, 3, 200)
    assert np.array_equal(c_a.behaviours, c_b.behaviours)
    assert np.array_equal(env_a.world_state.positions, env_b.world_state.positions)


def test_bad_controller_input():
    with pytest.raises(ValueError, match="p_explore_to_chain"):
        ChainController(1.5, 0.1)
    with pytest.raises(ValueError, match="p_chain_to_explore"):
        ChainController(0.5, -0.1)
    c = controller(2)
    with pytest.raises(ValueError, match="robot_1"):
        c.act({"robot_0": np.zeros(83, dtype=np.float32)})
    with pytest.raises(ValueError, match="layout"):
        c.act({"robot_0": np.zeros(10), "robot_1": np.zeros(10)})
    with pytest.raises(RuntimeError, match="reset"):
        ChainController().act({})
    with pytest.raises(ValueError, match=r"observations have shape \(3, 83\), expected one row per agent \(2, 83\)"):
        c.act_array(np.zeros((3, 83), dtype=np.float32))
    with pytest.raises(ValueError, match="layout"):
        c.act_array(np.zeros((2, 10), dtype=np.float32))
    with pytest.raises(RuntimeError, match="reset"):
        ChainController().act_array(np.zeros((2, 83), dtype=np.float32))


def test_the_unpublished_distances_and_gains_are_parameters_refused_by_name_when_unknown():
    from evaluation import PolicySpec, make_policy

    c = make_policy(PolicySpec("reference", {"orbit_radius": 0.22, "finished_reach": 0.375}), seed=0)
    assert (c.model.orbit_radius, c.model.finished_reach, c.model.chain_spacing) == (0.22, 0.375, 0.30)
    with pytest.raises(ValueError, match="unknown controller parameter 'orbit_radus'; did you mean 'orbit_radius'"):
        ChainController(orbit_radus=0.2)
    with pytest.raises(ValueError, match="'align_gain' = -1"):
        ChainController(align_gain=-1)


@pytest.mark.parametrize("use_kernels", [True, False])
def test_an_explorer_passes_a_first_member_on_its_far_side_from_the_nest(use_kernels):
    # paper 4: "an explorer moves along a chain towards its tail". Robot 0 holds a green first member 0.28 m from the
    # nest; robot 1 explores from beside the nest, its own orbit way (clockwise) leading it into the nest. It goes
    # round the member the other way, and joins (P(e->c) = 1) where only the member is in view: beyond it.
    positions = np.array([[0.28, 0.0], [0.0, 0.30]])
    env = chainenv.parallel_env(n_robots=2, prey_distance=None, **NO_NOISE)
    ranges = np.tile([0.8, 0.5, 0.5, 0.5], (2, 1))
    obs, _ = env.reset(seed=0, options={"scene": Scene(positions=positions, headings=np.array([0.0, 0.0]),
                                                       ranges=ranges)})
    obs, *_ = env.step({"robot_0": make_action(0, 0, "green"), "robot_1": make_action(0, 0, "off")})
    c = ChainController(1.0, 0.0, seed=0, use_kernels=use_kernels)
    c.reset(list(env.possible_agents), seed=0)
    c.behaviour[:] = [Behaviour.CHAIN, Behaviour.EXPLORE]
    c.follow[:] = [Led.BLUE, Led.GREEN]
    c.circle_sign[:] = -1.0
    nearest_to_nest = np.inf
    for _ in range(150):
        obs, *_ = env.step(c.act(obs))
        nearest_to_nest = min(nearest_to_nest, np.hypot(*env.world_state.positions[1]))
        if c.behaviours[1] == Behaviour.CHAIN:
            break
    member, joined_at = env.world_state.positions
    assert c.behaviours.tolist() == [Behaviour.CHAIN, Behaviour.CHAIN]
    assert nearest_to_nest > 0.2, "it never touches the nest (contact at 0.16 m)"
    assert np.hypot(*joined_at) > np.hypot(*member) + 0.15, "it joins beyond the member, out of the nest's view"


@pytest.mark.parametrize("use_kernels", [True, False])
def test_an_explorer_goes_on_only_to_a_neighbour_of_the_member_it_follows(use_kernels):
    # robot 0 passes a yellow member 0.58 m from the nest; the nest (blue) is in view but is no neighbour of it
    state = placed_state([[0.45, 0.25], [0.58, 0.0]], leds=[Led.OFF, Led.YELLOW], ranges=(0.8, 0.55, 0.55, 0.55),
                         **NO_NOISE)
    for blue_member, goes_to in ((None, Led.YELLOW), ((0.86, 0.05), Led.BLUE)):
        scene = state if blue_member is None else placed_state(
            [[0.45, 0.25], [0.58, 0.0], blue_member], leds=[Led.OFF, Led.YELLOW, Led.BLUE],
            ranges=(0.8, 0.55, 0.55, 0.55), **NO_NOISE)
        c = ChainController(0.0, 0.0, seed=0, use_kernels=use_kernels)
        c.reset(["robot_0"], seed=0)
        c.behaviour[:] = Behaviour.EXPLORE
        c.follow[:] = Led.YELLOW
        c.act(robot_0_sees(scene))
        assert c.behaviours[0] == Behaviour.EXPLORE and c.follow[0] == goes_to
