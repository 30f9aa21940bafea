"""Frames drawn from hand-placed states: colours where the objects are, the image orientation, the path highlight,
the video/PNG writers and the pygame window (SDL dummy driver)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

Image = pytest.importorskip("PIL.Image", reason="the render tests write images with Pillow (the render extra)")

from chainenv.config import ChainEnvConfig  # noqa: E402
from chainenv.layout import Led  # noqa: E402
from chainenv.path import analyse_chains  # noqa: E402
from chainenv.render import (BEHAVIOUR_COLOURS, FLOOR, HEADING, LED_COLOURS, PATH, RANGE, ROBOT_BODY,  # noqa: E402
                             WALL, WALL_WIDTH, HumanWindow, render_frame, write_png, write_video)
from chainenv.world import WorldState, make_state  # noqa: E402

SIZE = 600
RANGES = [0.8, 0.5, 0.5, 0.5]  # red, blue, green, yellow


def scene(positions: list[tuple[float, float]], leds: list[Led], headings: list[float] | None = None,
          prey: tuple[float, float] | None = (0.6, 0.0)) -> WorldState:
    """A hand-placed state: prey at distance 0.6 (or none), every robot with RANGES."""
    config = ChainEnvConfig(n_robots=len(positions), prey_distance=None if prey is None else float(np.hypot(*prey)))
    n = len(positions)
    return make_state(config, np.array(positions, dtype=float).reshape(n, 2),
                      np.zeros(n) if headings is None else np.array(headings), np.array(leds, dtype=int),
                      np.tile(RANGES, (n, 1)), None if prey is None else np.array(prey))


def pixel_at(frame: np.ndarray, state: WorldState, xy: tuple[float, float]) -> np.ndarray:
    """The (3,) RGB pixel under world point xy: the frame shows the arena plus WALL_WIDTH, y up."""
    extent = state.config.half_size + WALL_WIDTH
    size = frame.shape[0]
    col = int((xy[0] + extent) / (2 * extent) * size)
    row = int((extent - xy[1]) / (2 * extent) * size)
    return frame[row, col].astype(int)


def dominant(px: np.ndarray) -> str | None:
    """'red', 'green' or 'blue' if that channel exceeds both others by 60, else None."""
    for i, name in enumerate(("red", "green", "blue")):
        if all(px[i] > px[j] + 60 for j in range(3) if j != i):
            return name
    return None


@pytest.fixture
def path_state() -> WorldState:
    """D = 0.6: one green robot at (0.40, 0) sees the nest and touches the prey's 0.30 m zone."""
    return scene([(0.40, 0.0)], [Led.GREEN])


@pytest.mark.parametrize("size", [64, 301, 600])
def test_frame_is_uint8_square_rgb(path_state: WorldState, size: int) -> None:
    frame = render_frame(path_state, size=size)
    assert frame.dtype == np.uint8
    assert frame.shape == (size, size, 3)


def test_walls_frame_the_floor(path_state: WorldState) -> None:
    frame = render_frame(path_state)
    assert tuple(frame[0, 0]) == WALL
    assert tuple(frame[SIZE // 2, SIZE - 1]) == WALL
    assert tuple(pixel_at(frame, path_state, (-2.0, 2.0))) == FLOOR


def test_nest_is_blue_and_prey_is_red(path_state: WorldState) -> None:
    frame = render_frame(path_state)
    assert dominant(pixel_at(frame, path_state, (0.0, 0.0))) == "blue"
    assert dominant(pixel_at(frame, path_state, (0.6, 0.0))) == "red"


def test_no_prey_means_no_red() -> None:
    state = scene([(1.0, 1.0)], [Led.OFF], prey=None)
    frame = render_frame(state).astype(int)
    red = (frame[..., 0] > frame[..., 1] + 60) & (frame[..., 0] > frame[..., 2] + 60)
    assert not red.any()


def test_robot_centre_shows_its_led() -> None:
    state = scene([(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0)], [Led.GREEN, Led.OFF, Led.YELLOW])
    frame = render_frame(state)
    assert dominant(pixel_at(frame, state, (-1.0, 0.0))) == "green"
    off = pixel_at(frame, state, (1.0, 0.0))
    assert dominant(off) != "green"
    assert tuple(off) == LED_COLOURS[Led.OFF]
    assert tuple(pixel_at(frame, state, (0.0, -1.0))) == LED_COLOURS[Led.YELLOW]


def test_robot_in_plus_x_plus_y_quadrant_is_top_right() -> None:
    state = scene([(1.5, 1.5)], [Led.GREEN], prey=None)
    frame = render_frame(state).astype(int)
    green = (frame[..., 1] > frame[..., 0] + 60) & (frame[..., 1] > frame[..., 2] + 60)  # (H, W)
    rows, cols = np.nonzero(green)
    assert len(rows) > 0
    assert rows.max() < SIZE // 2  # top half: image rows grow downwards, world y upwards
    assert cols.min() > SIZE // 2  # right half


def test_heading_tick_points_along_heading() -> None:
    r = ChainEnvConfig().robot_radius
    state = scene([(-1.0, -1.0)], [Led.BLUE], headings=[np.pi / 2], prey=None)
    frame = render_frame(state)
    assert tuple(pixel_at(frame, state, (-1.0, -1.0 + 0.8 * r))) == HEADING
    assert tuple(pixel_at(frame, state, (-1.0, -1.0 - 0.8 * r))) == ROBOT_BODY


def test_path_is_highlighted_only_when_there_is_one(path_state: WorldState) -> None:
    analysis = analyse_chains(path_state)
    assert analysis.path == (0,)
    midpoint = (0.20, 0.0)  # between the nest and the first path robot
    assert tuple(pixel_at(render_frame(path_state, analysis), path_state, midpoint)) == PATH
    assert tuple(pixel_at(render_frame(path_state), path_state, midpoint)) == FLOOR
    dark = scene([(0.40, 0.0)], [Led.OFF])
    no_path = analyse_chains(dark)
    assert no_path.path is None
    assert tuple(pixel_at(render_frame(dark, no_path), dark, midpoint)) == FLOOR


def test_path_passes_through_every_path_robot() -> None:
    state = scene([(0.40, 0.0), (0.70, 0.0)], [Led.GREEN, Led.YELLOW], prey=(1.1, 0.0))
    analysis = analyse_chains(state)
    assert analysis.path == (0, 1)
    frame = render_frame(state, analysis)
    for midpoint in [(0.20, 0.0), (0.55, 0.0), (0.90, 0.0)]:
        assert tuple(pixel_at(frame, state, midpoint)) == PATH


def test_show_ranges_draws_the_blue_range_ring() -> None:
    state = scene([(-1.0, -1.0)], [Led.BLUE], prey=None)
    on_ring = (-1.0, -1.0 + RANGES[1])
    assert tuple(pixel_at(render_frame(state, show_ranges=True), state, on_ring)) == RANGE
    assert tuple(pixel_at(render_frame(state), state, on_ring)) == FLOOR


def test_behaviours_outline_robots_in_palette_colours() -> None:
    r = ChainEnvConfig().robot_radius
    state = scene([(-1.0, 1.0), (1.0, -1.0)], [Led.OFF, Led.GREEN], prey=None)
    frame = render_frame(state, behaviours=np.array([0, 3]))
    assert tuple(pixel_at(frame, state, (-1.0 - r - 0.01, 1.0))) == BEHAVIOUR_COLOURS[0]
    assert tuple(pixel_at(frame, state, (1.0, -1.0 - r - 0.01))) == BEHAVIOUR_COLOURS[3]
    assert tuple(pixel_at(render_frame(state), state, (-1.0 - r - 0.01, 1.0))) == FLOOR


@pytest.mark.parametrize("behaviours", [np.array([0]), np.array([0, len(BEHAVIOUR_COLOURS)]), np.array([0.0, 1.0])])
def test_bad_behaviours_are_refused(behaviours: np.ndarray) -> None:
    state = scene([(-1.0, 1.0), (1.0, -1.0)], [Led.OFF, Led.GREEN], prey=None)
    with pytest.raises(ValueError, match="behaviours"):
        render_frame(state, behaviours=behaviours)


def test_write_video_gif_has_every_frame(path_state: WorldState, tmp_path) -> None:
    frames = [render_frame(path_state, size=80), render_frame(path_state, analyse_chains(path_state), size=80),
              render_frame(path_state, size=80, show_ranges=True)]
    out = write_video(frames, tmp_path / "run.gif", fps=10)
    assert out == tmp_path / "run.gif"
    with Image.open(out) as gif:
        assert gif.n_frames == 3
        assert gif.size == (80, 80)


@pytest.mark.parametrize("name", ["run.avi", "run", "run.png"])
def test_write_video_unknown_suffix_names_the_path(path_state: WorldState, tmp_path, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        write_video([render_frame(path_state, size=32)], tmp_path / name)


@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is None, reason="imageio-ffmpeg not installed")
def test_write_video_mp4(path_state: WorldState, tmp_path) -> None:
    out = write_video([render_frame(path_state, size=64)] * 5, tmp_path / "run.mp4")
    assert out.stat().st_size > 0


@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is not None, reason="imageio-ffmpeg installed")
def test_write_video_mp4_without_ffmpeg_says_how_to_install(path_state: WorldState, tmp_path) -> None:
    with pytest.raises(ImportError, match=r"chainenv\[render\]"):
        write_video([render_frame(path_state, size=64)], tmp_path / "run.mp4")


def test_write_png_round_trips(path_state: WorldState, tmp_path) -> None:
    frame = render_frame(path_state, analyse_chains(path_state), size=120)
    out = write_png(frame, tmp_path / "frame.png")
    with Image.open(out) as png:
        assert np.array_equal(np.asarray(png.convert("RGB")), frame)


def test_human_window_shows_frames_with_dummy_driver(path_state: WorldState, monkeypatch) -> None:
    pygame = pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    frame = render_frame(path_state, size=200)
    window = HumanWindow(fps=1000)
    try:
        window.show(frame)
        window.show(frame)
        surface = pygame.display.get_surface()
        assert surface.get_size() == (200, 200)
        for col, row in [(100, 100), (0, 0), (150, 60)]:
            assert tuple(surface.get_at((col, row)))[:3] == tuple(frame[row, col])
    finally:
        window.close()
    window.close()  # a second close is harmless
    assert not pygame.display.get_init()
