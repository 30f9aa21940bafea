"""Pictures of a `WorldState`: a numpy rasteriser for frames, a pygame window, GIF/MP4/PNG writers.

Frames are drawn with numpy alone (no fonts, no anti-aliasing), so `rgb_array` rendering needs no optional
dependency. pygame, Pillow and imageio are imported only where a window or a file is asked for.

Legend: light floor inside dark walls; nest = blue disc; prey = red disc; robot = grey disc whose inner disc shows
its LED (off = dark grey) and whose black tick points along its heading; the current path = magenta line from the
nest through its robots to the prey; optional thin rings = each robot's blue perception range; optional outline =
the robot's behaviour, coloured by `BEHAVIOUR_COLOURS[behaviour]`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

import numpy as np

from chainenv.path import ChainAnalysis
from chainenv.world import WorldState

Colour = tuple[int, int, int]

WALL: Colour = (60, 60, 60)
FLOOR: Colour = (236, 236, 230)
NEST: Colour = (40, 90, 230)
PREY: Colour = (220, 40, 40)
ROBOT_BODY: Colour = (150, 150, 150)
HEADING: Colour = (20, 20, 20)
PATH: Colour = (230, 0, 200)
RANGE: Colour = (140, 160, 225)
LED_COLOURS: tuple[Colour, ...] = ((70, 70, 70), (30, 100, 255), (30, 190, 60), (240, 210, 30))
"""Indexed by `Led` value: off, blue, green, yellow."""
BEHAVIOUR_COLOURS: tuple[Colour, ...] = ((255, 140, 0), (0, 200, 220), (140, 60, 200), (120, 70, 20))
"""Outline per behaviour index, in the reference controller's order: search, explore, chain, finished."""

WALL_WIDTH = 0.05  # metres of wall drawn around the arena
LED_DISC_FRACTION = 0.55  # LED disc radius as a fraction of the robot radius
PATH_WIDTH = 0.025  # metres
TICK_WIDTH = 0.015  # metres
OUTLINE_WIDTH = 0.02  # metres
RANGE_WIDTH = 0.008  # metres (drawn at least one pixel wide)


class Canvas:
    """An (H, W, 3) uint8 image of the square [-half, half]^2 of the world; world y points up, image rows down."""

    def __init__(self, size: int, half: float, background: Colour) -> None:
        self.image = np.empty((size, size, 3), dtype=np.uint8)  # (size, size, 3)
        self.image[:] = background
        self.half = half
        self.scale = size / (2 * half)  # pixels per metre

    def pixel(self, xy: np.ndarray) -> np.ndarray:
        """(2,) world point -> (2,) continuous pixel coordinates (column, row)."""
        return np.array([(xy[0] + self.half) * self.scale, (self.half - xy[1]) * self.scale])

    def _width(self, metres: float) -> float:
        return max(metres * self.scale, 1.0)

    def _window(self, lo: np.ndarray, hi: np.ndarray) -> tuple[tuple[slice, slice], np.ndarray, np.ndarray]:
        """Slices of the pixels in the pixel box [lo, hi] (clipped) and their centres: cols (1, w), rows (h, 1)."""
        height, width = self.image.shape[:2]
        c0, r0 = np.maximum(np.floor(lo).astype(int), 0)
        c1, r1 = np.maximum(np.minimum(np.ceil(hi).astype(int), [width, height]), [c0, r0])  # empty if off-image
        cols = np.arange(c0, c1) + 0.5
        rows = np.arange(r0, r1) + 0.5
        return (slice(r0, r1), slice(c0, c1)), cols[None, :], rows[:, None]

    def rect(self, lo: np.ndarray, hi: np.ndarray, colour: Colour) -> None:
        """Fill the axis-aligned world box with corners lo (2,) and hi (2,)."""
        a, b = self.pixel(lo), self.pixel(hi)
        window, _, _ = self._window(np.minimum(a, b), np.maximum(a, b))
        self.image[window] = colour

    def disc(self, centre: np.ndarray, radius: float, colour: Colour) -> None:
        """Fill the world disc of `radius` metres around `centre` (2,)."""
        p, r = self.pixel(centre), max(radius * self.scale, 0.5)
        window, x, y = self._window(p - r, p + r)
        self.image[window][(x - p[0]) ** 2 + (y - p[1]) ** 2 <= r**2] = colour

    def ring(self, centre: np.ndarray, radius: float, width: float, colour: Colour) -> None:
        """Draw a circle outline of `radius` and line `width` (metres) around `centre` (2,)."""
        p, r, half_w = self.pixel(centre), radius * self.scale, self._width(width) / 2
        window, x, y = self._window(p - r - half_w, p + r + half_w)
        self.image[window][np.abs(np.hypot(x - p[0], y - p[1]) - r) <= half_w] = colour

    def segment(self, a: np.ndarray, b: np.ndarray, width: float, colour: Colour) -> None:
        """Draw a line of `width` metres with round caps from world point a (2,) to b (2,)."""
        pa, pb, half_w = self.pixel(a), self.pixel(b), self._width(width) / 2
        window, x, y = self._window(np.minimum(pa, pb) - half_w, np.maximum(pa, pb) + half_w)
        d = pb - pa
        t = np.clip(((x - pa[0]) * d[0] + (y - pa[1]) * d[1]) / max(d @ d, 1e-12), 0.0, 1.0)  # (h, w)
        self.image[window][np.hypot(x - pa[0] - t * d[0], y - pa[1] - t * d[1]) <= half_w] = colour


def render_frame(state: WorldState, analysis: ChainAnalysis | None = None, size: int = 600,
                 show_ranges: bool = False, behaviours: np.ndarray | None = None) -> np.ndarray:
    """Draw the arena, nest, prey, robots and current path as a (size, size, 3) uint8 RGB frame."""
    c = state.config
    n = state.n_robots
    if behaviours is not None:
        behaviours = np.asarray(behaviours)
        in_palette = np.issubdtype(behaviours.dtype, np.integer) and np.all(
            (behaviours >= 0) & (behaviours < len(BEHAVIOUR_COLOURS)))
        if behaviours.shape != (n,) or not in_palette:
            raise ValueError(f"behaviours must be {n} integers in 0..{len(BEHAVIOUR_COLOURS) - 1}, got {behaviours!r}")
    canvas = Canvas(size, c.half_size + WALL_WIDTH, WALL)
    canvas.rect(np.full(2, -c.half_size), np.full(2, c.half_size), FLOOR)
    if show_ranges:
        for p, r in zip(state.positions, state.range_of("blue")):
            canvas.ring(p, r, RANGE_WIDTH, RANGE)
    if analysis is not None and analysis.path is not None:
        points = [state.nest, *state.positions[list(analysis.path)], state.prey]
        for a, b in zip(points, points[1:]):
            canvas.segment(a, b, PATH_WIDTH, PATH)
    canvas.disc(state.nest, c.nest_radius, NEST)
    if state.prey is not None:
        canvas.disc(state.prey, c.prey_radius, PREY)
    r = c.robot_radius
    led_r = LED_DISC_FRACTION * r
    for i in range(n):
        p = state.positions[i]
        if behaviours is not None:
            canvas.disc(p, r + OUTLINE_WIDTH, BEHAVIOUR_COLOURS[behaviours[i]])
        canvas.disc(p, r, ROBOT_BODY)
        heading = np.array([np.cos(state.headings[i]), np.sin(state.headings[i])])  # (2,)
        canvas.segment(p + led_r * heading, p + (r - TICK_WIDTH / 2) * heading, TICK_WIDTH, HEADING)  # inside rim
        canvas.disc(p, led_r, LED_COLOURS[state.leds[i]])
    return canvas.image


NO_WINDOW_DRIVERS = ("offscreen", "dummy")
"""SDL video drivers that show nothing; SDL falls back to them when it finds no display."""


def check_human_display() -> None:
    """Refuse render_mode="human" where no window can show: pygame missing, or SDL finds no display.

    A driver without a window is accepted only when asked for by name (SDL_VIDEODRIVER=dummy, e.g. in CI).
    """
    try:
        import pygame
    except ImportError:
        raise RuntimeError('render_mode="human" needs pygame, which is not installed: pip install '
                           'chainenv[render], or use render_mode="rgb_array"') from None
    was_open = pygame.display.get_init()  # another window may be showing: leave it be
    try:
        pygame.display.init()
    except pygame.error as error:  # e.g. SDL_VIDEODRIVER=x11 and no X server
        raise RuntimeError(f'render_mode="human" found no display: SDL says {str(error)!r}; use '
                           'render_mode="rgb_array"') from None
    driver = pygame.display.get_driver()
    if not was_open:
        pygame.display.quit()
    if driver in NO_WINDOW_DRIVERS and os.environ.get("SDL_VIDEODRIVER") != driver:
        shown = ", ".join(f"{name}={os.environ.get(name, 'unset')}" for name in ("DISPLAY", "WAYLAND_DISPLAY"))
        raise RuntimeError(f'render_mode="human" found no display (SDL fell back to its {driver!r} video driver; '
                           f'{shown}): use render_mode="rgb_array", or set SDL_VIDEODRIVER=dummy to run without '
                           'a window')


class HumanWindow:
    """A pygame window that shows frames, opened at the first `show` so that importing needs no pygame."""

    def __init__(self, fps: int | None = None, caption: str = "chainenv") -> None:
        self.fps = fps
        self.caption = caption
        self._screen = None
        self._clock = None

    def show(self, frame: np.ndarray) -> None:
        """Blit an (H, W, 3) uint8 frame, handle window events, and wait to keep `fps` if one was given."""
        import pygame

        if self._screen is None:
            pygame.display.init()
            pygame.display.set_caption(self.caption)
            self._screen = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
            self._clock = pygame.time.Clock()
        pygame.event.pump()  # keeps the window responsive
        pygame.surfarray.blit_array(self._screen, np.ascontiguousarray(frame.transpose(1, 0, 2)))  # (W, H, 3)
        pygame.display.flip()
        if self.fps:
            self._clock.tick(self.fps)

    def close(self) -> None:
        """Close the window (harmless if it never opened)."""
        if self._screen is not None:
            import pygame

            pygame.display.quit()
            self._screen = None
            self._clock = None


def write_video(frames: Sequence[np.ndarray], path: str | Path, fps: int = 25) -> Path:
    """Write (H, W, 3) uint8 frames as an animated .gif (Pillow) or .mp4 (imageio-ffmpeg); returns the path."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"cannot write video {str(path)!r}: suffix must be .gif or .mp4")
    if not frames:
        raise ValueError(f"cannot write video {str(path)!r}: no frames")
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        Image = _pillow()
        images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
        return path
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401  (provides the ffmpeg binary imageio writes .mp4 with)
    except ImportError as error:
        raise ImportError(f"writing {str(path)!r} needs imageio and imageio-ffmpeg: "
                          "pip install chainenv[render]") from error
    imageio.mimwrite(path, [np.asarray(f, dtype=np.uint8) for f in frames], fps=fps)
    return path


def write_png(frame: np.ndarray, path: str | Path) -> Path:
    """Write one (H, W, 3) uint8 frame as a PNG (Pillow); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _pillow().fromarray(np.asarray(frame, dtype=np.uint8)).save(path, format="PNG")
    return path


def _pillow() -> ModuleType:
    """The PIL.Image module, or an ImportError that says how to install it."""
    try:
        from PIL import Image
    except ImportError as error:
        raise ImportError("writing images needs Pillow: pip install chainenv[render]") from error
    return Image
