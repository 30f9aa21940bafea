"""Sensors on hand-placed worlds: IR distances, camera bearings and ranges, coarse far distances."""

import numpy as np
import pytest

from chainenv import Led
from chainenv.layout import BLOB_COS, BLOB_DISTANCE, BLOB_SIN, BLOB_VALID, ObservationLayout
from chainenv.sensors import camera_blobs, coarse_distance, ir_distances, ir_readings, observe
from conftest import placed_state

NO_NOISE = dict(ir_noise=0.0, camera_bearing_noise=0.0, camera_distance_noise=0.0)


@pytest.mark.parametrize("sensor", [0, 4, 11])
def test_ir_sees_wall_at_known_distance_on_the_sensor_facing_it(sensor, rng):
    gap = 0.05  # wall at x = +2.5, robot surface 5 cm from it
    heading = -2 * np.pi * sensor / 15  # turns `sensor` towards +x
    state = placed_state([[2.5 - 0.06 - gap, 0.0]], headings=[heading], **NO_NOISE)
    distances = ir_distances(state)[0]
    assert distances[sensor] == pytest.approx(gap)
    readings = ir_readings(state, rng)[0]
    assert readings[sensor] == pytest.approx(1 - gap / 0.15)
    opposite = (sensor + 7) % 15
    assert readings[opposite] == 0.0


def test_ir_sees_another_robot_in_front_and_nothing_beyond_range(rng):
    state = placed_state([[1.0, 1.0], [1.0 + 0.12 + 0.08, 1.0], [-1.0, -1.0]], **NO_NOISE)
    distances = ir_distances(state)
    assert distances[0, 0] == pytest.approx(0.08)  # surface to surface straight ahead
    assert distances[1, 7] > 0.07  # robot 1 looks at robot 0 only obliquely with sensors 7 and 8
    assert np.all(distances[2] == 0.15)  # alone: nothing within range on any sensor
    assert np.all(ir_readings(state, rng)[2] == 0.0)


def test_ir_sees_nest_and_reads_one_when_touching(rng):
    state = placed_state([[0.10 + 0.06, 0.0]], headings=[np.pi], **NO_NOISE)
    assert ir_readings(state, rng)[0, 0] == pytest.approx(1.0)


def test_camera_sees_nest_at_the_right_bearing(rng):
    # robot north-east of the nest, facing north: the nest is behind-left, at 135 degrees.
    state = placed_state([[0.2, 0.2]], headings=[np.pi / 2], **NO_NOISE)
    blue = camera_blobs(state, "blue", rng)[0]
    assert blue[0, BLOB_VALID] == 1.0
    bearing = np.arctan2(blue[0, BLOB_SIN], blue[0, BLOB_COS])
    assert np.degrees(bearing) == pytest.approx(135.0)
    assert blue[0, BLOB_DISTANCE] == pytest.approx(np.hypot(0.2, 0.2))
    assert np.all(blue[1:] == 0.0)


def test_camera_respects_each_robots_own_range(rng):
    state = placed_state([[0.45, 0.0], [-0.55, 0.0]], ranges=(0.8, 0.5, 0.5, 0.5), **NO_NOISE)
    blue = camera_blobs(state, "blue", rng)
    assert blue[0, 0, BLOB_VALID] == 1.0  # nest at 0.45 < 0.5
    assert blue[1, 0, BLOB_VALID] == 0.0  # nest at 0.55 > 0.5
    per_robot = placed_state([[0.45, 0.0], [-0.45, 0.0]], **NO_NOISE)
    ranges = np.array(per_robot.ranges)
    ranges[1, 1] = 0.40  # robot 1 draws a shorter blue range
    from chainenv import make_state
    per_robot = make_state(per_robot.config, per_robot.positions, per_robot.headings, per_robot.leds, ranges, None)
    blue = camera_blobs(per_robot, "blue", rng)
    assert blue[0, 0, BLOB_VALID] == 1.0 and blue[1, 0, BLOB_VALID] == 0.0


def test_camera_sees_lit_robots_nearest_first_but_not_itself(rng):
    positions = [[1.0, 1.0], [1.2, 1.0], [1.0, 1.35], [1.4, 1.0], [1.0, 0.6]]
    leds = [Led.GREEN, Led.GREEN, Led.GREEN, Led.YELLOW, Led.OFF]
    state = placed_state(positions, leds=leds, **NO_NOISE)
    green = camera_blobs(state, "green", rng)[0]
    assert list(green[:, BLOB_VALID]) == [1.0, 1.0, 0.0, 0.0]  # robots 1 and 2, not itself, not yellow or off
    assert green[0, BLOB_DISTANCE] == pytest.approx(0.2) and green[1, BLOB_DISTANCE] > 0.3
    assert camera_blobs(state, "yellow", rng)[0, 0, BLOB_VALID] == 1.0


def test_far_distances_are_coarse(rng):
    a = placed_state([[0.46, 0.0]], **NO_NOISE)
    b = placed_state([[0.49, 0.0]], **NO_NOISE)
    da = camera_blobs(a, "blue", rng)[0, 0, BLOB_DISTANCE]
    db = camera_blobs(b, "blue", rng)[0, 0, BLOB_DISTANCE]
    assert da == db == pytest.approx(0.525)  # both in the 0.45-0.60 bin
    near = placed_state([[0.25, 0.0]], **NO_NOISE)
    assert camera_blobs(near, "blue", rng)[0, 0, BLOB_DISTANCE] == pytest.approx(0.25)
    assert np.array_equal(coarse_distance(np.array([0.1, 0.31, 0.44]), 0.30, 0.15), [0.1, 0.375, 0.375])


def test_prey_seen_only_within_red_range(rng):
    seen = placed_state([[0.6 - 0.75, 0.0]], prey=(0.6, 0.0), **NO_NOISE)
    unseen = placed_state([[0.6 - 0.85, 0.0]], prey=(0.6, 0.0), **NO_NOISE)
    assert camera_blobs(seen, "red", rng)[0, 0, BLOB_VALID] == 1.0
    assert camera_blobs(unseen, "red", rng)[0, 0, BLOB_VALID] == 0.0


def test_observation_layout_reads_the_parts(rng):
    state = placed_state([[0.2, 0.0], [1.0, 1.0]], leds=[Led.YELLOW, Led.OFF], headings=[np.pi, 0.0], **NO_NOISE)
    obs = observe(state, rng)
    layout = ObservationLayout(ir_count=15, blobs_per_colour=4)
    assert obs.shape == (2, layout.size) and obs.dtype == np.float32
    assert layout.led_of(obs).tolist() == [Led.YELLOW, Led.OFF]
    assert layout.blob_view(obs, "blue")[0, 0, BLOB_COS] == pytest.approx(1.0)  # nest straight ahead
    assert obs[0, layout.ir][0] > 0  # ... and close enough for the front IR
    assert np.all(layout.blob_view(obs, "red")[..., BLOB_VALID] == 0)  # no prey in this world


def test_noise_is_small_and_seeded():
    state = placed_state([[0.2, 0.0]], headings=[np.pi])
    a = observe(state, np.random.default_rng(1))
    b = observe(state, np.random.default_rng(1))
    clean = observe(placed_state([[0.2, 0.0]], headings=[np.pi], **NO_NOISE), np.random.default_rng(1))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, clean)
    assert np.max(np.abs(a - clean)) < 0.15
