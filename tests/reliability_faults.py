"""Faulty policies for the reliability tests, importable by dotted path from pool and Ray workers.

Sweeps start fresh interpreters, so these are named as 'reliability_faults.Raising' etc. with this folder on the
workers' path (process pools inherit the test's sys.path; Ray workers get it through PYTHONPATH).
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

from chainenv import Led, make_action


class Still:
    """Stands still showing blue: a cheap, deterministic policy."""

    def __init__(self, seed: int | None = None) -> None:
        self.agents: list[str] = []

    def reset(self, agents: list[str], seed: int | None) -> None:
        self.agents = list(agents)

    def act(self, observations: dict) -> dict:
        return {a: make_action(0.0, 0.0, Led.BLUE) for a in self.agents}


class Raising(Still):
    """Raises on its first action when `fail` is set: a cell whose trial raises."""

    def __init__(self, seed: int | None = None, fail: bool = False) -> None:
        super().__init__(seed)
        self.fail = fail

    def act(self, observations: dict) -> dict:
        if self.fail:
            raise ZeroDivisionError("injected fault in Raising.act")
        return super().act(observations)


class DieOnce(Still):
    """Kills its own worker process (SIGKILL) on its first action, unless `marker` exists; creates the marker first.

    So the first attempt at the cell loses its worker and the retry runs normally. The driver builds the policy once
    to check it (`check_policies`) but never calls `act`, so the driver survives.
    """

    def __init__(self, seed: int | None = None, marker: str = "") -> None:
        super().__init__(seed)
        self.marker = Path(marker)

    def act(self, observations: dict) -> dict:
        if not self.marker.exists():
            self.marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return super().act(observations)
