"""The numba kernels against their plain numpy references, bit for bit, on random worlds (hypothesis).

Worlds are drawn crowded on purpose (clusters, overlaps, robots on top of each other, at the walls, the nest and
the prey), and some ranges are set to exactly the distance of a blob, so that ties and range boundaries are hit.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import chainenv
from chainenv import kernels, make_config, make_state
from chainenv.layout import ACTION_LAYOUT
from chainenv.path import analyse_chains, analyse_chains_reference
from chainenv.sensors import _ir_offsets, _NO_PREY, ir_activation, ir_distances, observe, observe_reference
from chainenv.world import World

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def worlds(draw) -> chainenv.WorldState:
    n = draw(st.integers(1, 30))
    seed = draw(st.integers(0, 2**32 - 1))
    spread = draw(st.sampled_from([0.05, 0.2, 0.5, 2.4]))
    prey_distance = draw(st.sampled_from([None, 0.6, 1.8, 3.0]))
    noise = draw(st.sampled_from(["default", "zero"]))
    k = draw(st.sampled_from([1, 2, 4]))
    rng = np.random.default_rng(seed)
    fields = dict(n_robots=n, prey_distance=prey_distance, blobs_per_colour=k)
    if noise == "zero":
        fields.update(ir_noise=0.0, camera_bearing_noise=0.0, camera_distance_noise=0.0)
    config = make_config(**fields)
    prey = None
    if prey_distance is not None:
        angle = rng.choice([np.pi / 4, -3 * np.pi / 4]) if prey_distance == 3.0 else rng.uniform(-np.pi, np.pi)
        prey = prey_distance * np.array([np.cos(angle), np.sin(angle)])
    anchors = np.array([[0.0, 0.0], [2.4, 2.4], [-2.45, 0.3]] + ([list(prey)] if prey is not None else []))
    centre = anchors[rng.integers(len(anchors))]
    positions = np.clip(centre + rng.normal(0.0, spread, (n, 2)), -2.5, 2.5)
    if n >= 2 and rng.random() < 0.3:
        positions[1] = positions[0]  # two robots on the same spot: equal distances, overlapping discs
    headings = rng.uniform(-np.pi, np.pi, n)
    if rng.random() < 0.3:
        headings[: n // 2] = rng.choice([0.0, np.pi / 2, -np.pi, np.pi])  # rays exactly along the axes
    leds = rng.integers(0, 4, n)
    ranges = np.hstack([rng.uniform(0.7, 0.9, (n, 1)), rng.uniform(0.35, 0.6, (n, 3))])
    if n >= 2 and rng.random() < 0.5:  # a range exactly equal to a distance: the <= boundary
        i, j = rng.choice(n, 2, replace=False)
        if leds[j] > 0:
            ranges[i, leds[j]] = np.hypot(*(positions[j] - positions[i]))
        ranges[i, 1] = np.hypot(*(0.0 - positions[i]))
    return make_state(config, positions, headings, leds, ranges, prey)


@SETTINGS
@given(worlds(), st.integers(0, 2**32 - 1))
def test_observe_kernels_equal_the_numpy_reference_and_draw_the_same_noise(state, noise_seed):
    rng_fast, rng_ref = np.random.default_rng(noise_seed), np.random.default_rng(noise_seed)
    fast = observe(state, rng_fast)
    ref = observe_reference(state, rng_ref)
    assert fast.dtype == ref.dtype == np.float32 and fast.shape == ref.shape
    assert np.array_equal(fast.view(np.uint32), ref.view(np.uint32))  # bit for bit, zeros' signs included
    assert rng_fast.bit_generator.state == rng_ref.bit_generator.state  # same number of draws


@SETTINGS
@given(worlds())
def test_ir_kernel_equals_the_reference(state):
    c = state.config
    clean = np.empty((state.n_robots, c.ir_count))
    prey = state.prey if state.prey is not None else _NO_PREY
    kernels.ir_activations(state.positions, state.headings, prey, state.prey is not None, _ir_offsets(c.ir_count),
                           c.robot_radius, c.ir_range, c.half_size, c.nest_radius, c.prey_radius, clean)
    assert np.array_equal(clean, ir_activation(ir_distances(state), c.ir_range))


@SETTINGS
@given(worlds())
def test_chain_search_kernel_equals_the_reference(state):
    fast, ref = analyse_chains(state), analyse_chains_reference(state)
    assert fast.path == ref.path
    assert np.array_equal(fast.depths, ref.depths) and fast.depths.dtype == ref.depths.dtype
    assert fast.longest_chain == ref.longest_chain
    assert fast.longest_chain_reach == ref.longest_chain_reach


def test_chain_search_finds_a_placed_path():
    from conftest import placed_state

    positions = [[0.25, 0.0], [0.5, 0.0], [0.75, 0.0]]
    state = placed_state(positions, leds=[2, 3, 1], prey=(1.0, 0.0))
    assert analyse_chains(state).path == analyse_chains_reference(state).path == (0, 1, 2)


@SETTINGS
@given(st.integers(1, 40), st.integers(0, 2**32 - 1))
def test_drive_forces_kernel_equals_the_numpy_expression(n, seed):
    rng = np.random.default_rng(seed)
    records = rng.normal(0.0, 1.0, (n + 1, 6))
    wheels = rng.uniform(-1, 1, (n, 2))
    wheels[: n // 3] = 0.0
    speed = wheels * 0.2
    forward = (speed[:, 0] + speed[:, 1]) / 2
    target_spin = (speed[:, 1] - speed[:, 0]) / 0.1
    mass, moment, dt = 0.7, 0.00126, 0.01
    forces = np.empty((n, 3))
    kernels.drive_forces(records, forward, target_spin, mass, moment, dt, forces)
    heading = np.stack([np.cos(records[:n, 0]), np.sin(records[:n, 0])], axis=1)
    expected = np.empty((n, 3))
    expected[:, :2] = mass * (heading * forward[:, None] - records[:n, 3:5]) / dt
    expected[:, 2] = moment * (target_spin - records[:n, 5]) / dt
    assert np.array_equal(forces.view(np.uint64), expected.view(np.uint64))


@SETTINGS
@given(st.integers(1, 40), st.integers(0, 2**32 - 1))
def test_split_actions_kernel_equals_clip_and_argmax(n, seed):
    rng = np.random.default_rng(seed)
    matrix = rng.choice([-2.0, -1.0, -0.0, 0.0, 0.5, 1.0, 3.0], size=(n, ACTION_LAYOUT.size))
    matrix[: n // 2] = rng.uniform(-1.5, 1.5, (n // 2, ACTION_LAYOUT.size))
    wheels, leds = np.empty((n, 2)), np.empty(n, dtype=np.int64)
    kernels.split_actions(matrix, wheels, leds)
    expected = np.clip(matrix[:, ACTION_LAYOUT.wheels], -1.0, 1.0)
    assert np.array_equal(wheels.view(np.uint64), expected.view(np.uint64))
    assert np.array_equal(leds, np.argmax(matrix[:, ACTION_LAYOUT.led_scores], axis=1))


@pytest.mark.parametrize("n", [1, 7, 20])
def test_direct_physics_path_equals_the_public_pymunk_path(n):
    config = make_config(n_robots=n, prey_distance=1.2)
    fast = World.random(config, np.random.default_rng(n))
    public = World.random(config, np.random.default_rng(n))
    public._direct = None  # pymunk.batch + Space.step, the documented API
    assert fast._direct is not None
    rng = np.random.default_rng(0)
    for _ in range(200):
        wheels = rng.uniform(-1, 1, (n, 2))
        leds = rng.integers(0, 4, n)
        fast.step(wheels, leds)
        public.step(wheels, leds)
    assert np.array_equal(fast._records, public._records)
    assert np.array_equal(fast.state().positions, public.state().positions)
