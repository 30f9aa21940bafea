"""Shared helpers: hand-placed scenes, reading a results DB that a running sweep writes."""

from __future__ import annotations

import importlib.util
import os
import sqlite3
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

from chainenv import Led, make_config, make_state  # noqa: E402

FIXED_RANGES = (0.8, 0.5, 0.5, 0.5)  # red, blue, green, yellow
HAVE_MATPLOTLIB = importlib.util.find_spec("matplotlib") is not None  # reports and compare need it (the eval extra)
NO_OUTPUTS = ["--png", "", "--gif", ""]  # main job options: no pictures (they need Pillow; most tests need none)


def placed_state(positions, leds=None, headings=None, prey=None, ranges=FIXED_RANGES, **config_fields):
    """A WorldState with robots at `positions` (metres), LEDs and headings, and the same ranges for every robot."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 2)
    n = len(positions)
    config = make_config(n_robots=n, prey_distance=None if prey is None else float(np.hypot(*prey)),
                         **config_fields)
    leds = np.full(n, Led.OFF) if leds is None else np.asarray(leds)
    headings = np.zeros(n) if headings is None else np.asarray(headings, dtype=float)
    ranges = np.tile(np.asarray(ranges, dtype=float), (n, 1))
    return make_state(config, positions, headings, leds, ranges, None if prey is None else np.asarray(prey, float))


@pytest.fixture
def rng():
    return np.random.default_rng(0)


def count_ok(db: Path) -> int:
    """Trials stored as 'ok' in a DB another process may be writing; 0 while it does not exist yet. Opened
    read-only, so that polling never creates the file (an empty file is not a results DB)."""
    if not Path(db).exists():
        return 0
    try:
        con = sqlite3.connect(f"{Path(db).resolve().as_uri()}?mode=ro", uri=True)
        try:
            return con.execute("SELECT count(*) FROM trials WHERE status='ok'").fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:
        return 0
