"""The batch engine's physics (`chainenv.batch`) against pymunk's (`chainenv.World`): contact-free motion to
rounding, crowds no deeper in overlap than pymunk's, robots always inside the arena; slots independent of each other.
"""

from __future__ import annotations

import numpy as np
import pytest

import chainenv
from chainenv import batch_kernels as bk
from chainenv.batch import BatchWorld, stream_state
from chainenv.env import ChainEnv
from chainenv.layout import BLOB_DISTANCE, BLOB_FIELDS, CAMERA_COLOURS
from chainenv.sensors import layout_for, observation_bounds
from chainenv.world import COLLISION_SLOP
from evaluation.engine_physics import crowd, free_motion


def test_contact_free_motion_matches_pymunk_to_1e_9_m_over_1000_steps():
    position_gap, heading_gap = free_motion(9, 1000, seed=0)
    assert position_gap < 1e-9
    assert heading_gap < 1e-9


@pytest.mark.parametrize("n_robots, goal, seed", [(20, (2.5, 2.5), 0), (50, (0.0, 0.0), 1), (100, (-2.5, 2.5), 2)])
def test_crowd_overlap_is_no_worse_than_pymunks_and_nobody_leaves_the_arena(n_robots, goal, seed):
    pymunk_run, engine_run = crowd(n_robots, goal, 400, seed)
    assert engine_run.inside and pymunk_run.inside
    assert engine_run.overlaps.max() <= pymunk_run.overlaps.max() + COLLISION_SLOP
    assert engine_run.overlaps[100:].mean() <= 1.1 * pymunk_run.overlaps[100:].mean()


def test_a_robot_braking_from_a_turn_stops_turning_exactly_with_no_subnormal_spin():
    """Braking leaves a residue in the spin that decays into subnormals (a hundred times slower to compute with);
    the physics sets it to 0, and the robots' headings then stay put bit for bit."""
    config = chainenv.make_config(n_robots=6, prey_distance=None)
    batch = BatchWorld(config, 1)
    positions = np.array([(x, y) for x in (-1.0, 0.0, 1.0) for y in (-1.0, 1.0)])
    batch.place(0, positions, np.linspace(-3.0, 3.0, 6), np.full((6, 4), 1.0), None, np.ones(4, dtype=np.uint64))
    turning = np.array([[-0.5, 0.5], [0.3, -0.3], [0.2, 0.6], [-0.7, 0.1], [0.4, 0.5], [-0.2, -0.9]])
    for _ in range(20):
        batch.step_physics(turning[None])
    spins_seen = []
    for step in range(200):
        batch.step_physics(np.zeros((1, 6, 2)))
        spins_seen.append(batch.field("spins")[0].copy())
        if step == 100:
            stopped = batch.field("headings")[0].copy()
    spins = np.array(spins_seen)
    assert not np.any((spins != 0) & (np.abs(spins) < bk.SMALLEST_NORMAL))
    assert np.all(spins[-100:] == 0.0)
    assert np.array_equal(batch.field("headings")[0], stopped)


def test_a_slot_is_laid_out_as_the_env_lays_out_the_same_seed():
    config = chainenv.make_config(n_robots=10, prey_distance=1.8)
    batch = BatchWorld(config, 3)
    batch.reset_slot(1, 42, 1.8)
    env = ChainEnv(config)
    env.reset(seed=42)
    state = env.world_state
    np.testing.assert_array_equal(batch.field("positions")[1], state.positions)
    np.testing.assert_array_equal(batch.field("headings")[1], state.headings)
    np.testing.assert_array_equal(batch.field("ranges")[1], state.ranges)
    np.testing.assert_array_equal(batch.field("prey")[1], state.prey)


def test_slots_do_not_depend_on_their_neighbours():
    """The same slot state stepped alone and beside other envs (in another position) gives the same bits."""
    config = chainenv.make_config(n_robots=10, prey_distance=0.6)
    rng = np.random.default_rng(3)
    wheels = rng.uniform(-1, 1, (10, 2))
    others = rng.uniform(-1, 1, (4, 10, 2))
    others[2] = wheels
    alone = BatchWorld(config, 1)
    alone.reset_slot(0, 7, 0.6)
    crowded = BatchWorld(config, 4)
    for b, seed in enumerate((1, 2, 7, 3)):
        crowded.reset_slot(b, seed, 0.6)
    for _ in range(300):
        alone.step_physics(wheels[None])
        crowded.step_physics(others)
    np.testing.assert_array_equal(crowded.field("positions")[2], alone.field("positions")[0])
    np.testing.assert_array_equal(crowded.field("velocities")[2], alone.field("velocities")[0])


def test_the_noise_stream_is_xoshiro256_starstar():
    """The reference values of xoshiro256** from state (1, 2, 3, 4) (Blackman & Vigna's C code)."""
    state = np.array([1, 2, 3, 4], dtype=np.uint64)
    got = [int(bk.next_u64(state)) for _ in range(3)]
    assert got == [11520, 0, 1509978240]


def test_uniform_and_normal_draws_have_the_right_moments():
    state = stream_state(5, 1)
    u = np.array([bk.uniform(state) for _ in range(20_000)])
    z = np.array([bk.normal_pair(state) for _ in range(10_000)]).ravel()
    assert u.min() >= 0.0 and u.max() < 1.0 and abs(u.mean() - 0.5) < 0.01
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_a_bad_seed_is_refused_by_name(seed):
    with pytest.raises(ValueError, match="seed"):
        stream_state(seed, 0)


def test_a_bad_batch_size_is_refused_by_name():
    with pytest.raises(ValueError, match="batch size"):
        BatchWorld(chainenv.make_config(), 0)


def test_a_start_of_another_n_is_refused_naming_the_batchs_n():
    batch = BatchWorld(chainenv.make_config(n_robots=10), 2)
    with pytest.raises(ValueError, match="positions.*N = 10"):
        batch.place(0, np.zeros((5, 2)), np.zeros(5), np.zeros((5, 4)), None, np.ones(4, dtype=np.uint64))


def test_only_the_blob_distances_can_exceed_the_reporting_limit():
    """The engine clips only the distances to the observation's high (`batch_kernels.observe`): every other
    element's high is 1, which IR readings (clipped), cosines, sines, validity flags and the LED one-hot never pass."""
    config = chainenv.make_config(blobs_per_colour=3)
    layout = layout_for(config)
    high = observation_bounds(config)[1]
    distances = np.zeros(layout.size, dtype=bool)
    for colour in CAMERA_COLOURS:
        distances[layout.blobs(colour).start + BLOB_DISTANCE:layout.blobs(colour).stop:BLOB_FIELDS] = True
    assert distances.sum() == 4 * 3 and np.all(high[~distances] == 1.0) and np.all(high[distances] > 1.0)
