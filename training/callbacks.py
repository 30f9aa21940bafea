"""SB3 callbacks for training: named episode scalars (`charts/...`), a plain tqdm progress bar, and a clean stop on
Ctrl-C."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm


class ChartsCallback(BaseCallback):
    """Logs per rollout, over the episodes that ended in it (one per env copy, not per robot):
    `charts/success_rate`, `charts/completion_time` (successful ones, seconds) and `charts/episodic_return`."""

    def __init__(self, n_robots: int) -> None:
        super().__init__()
        self.n_robots = n_robots
        self._episodes: list[tuple[bool, float | None, float]] = []  # (success, completion time, return)

    def _on_step(self) -> bool:
        for slot in np.flatnonzero(self.locals["dones"]):
            info = self.locals["infos"][slot]
            if slot % self.n_robots == 0 and "episode" in info:  # the first robot speaks for its copy
                success = bool(info.get("is_success", False))
                self._episodes.append((success, info.get("completion_time") if success else None,
                                       float(info["episode"]["r"])))
        return True

    def _on_rollout_end(self) -> None:
        if not self._episodes:
            return
        successes, times, returns = zip(*self._episodes)
        self.logger.record("charts/success_rate", float(np.mean(successes)))
        self.logger.record("charts/episodic_return", float(np.mean(returns)))
        done_times = [t for t in times if t is not None]
        if done_times:
            self.logger.record("charts/completion_time", float(np.mean(done_times)))
        self._episodes.clear()


class TqdmCallback(BaseCallback):
    """A progress bar over the timesteps of one `learn` call (SB3's own needs `rich`)."""

    def __init__(self, total: int) -> None:
        super().__init__()
        self.total = total
        self._bar: tqdm | None = None

    def _on_training_start(self) -> None:
        self._bar = tqdm(total=self.total, unit="step", dynamic_ncols=True)

    def _on_step(self) -> bool:
        self._bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        self._bar.close()


class StopOnInterrupt(BaseCallback):
    """Ctrl-C (SIGINT) ends `learn` after the current step instead of raising inside it, so that the model is whole
    and can be saved; a second Ctrl-C raises KeyboardInterrupt at once. `watch()` installs the handler (main thread
    only) and returns a function that puts the previous one back."""

    def __init__(self) -> None:
        super().__init__()
        self.requested = False

    def watch(self) -> Callable[[], None]:
        if threading.current_thread() is not threading.main_thread():
            return lambda: None  # signals reach the main thread only; a KeyboardInterrupt there still saves
        previous = signal.signal(signal.SIGINT, self._request)
        return lambda: signal.signal(signal.SIGINT, previous)

    def _request(self, signum: int, frame: object) -> None:
        self.requested = True
        signal.signal(signal.SIGINT, signal.default_int_handler)

    def _on_step(self) -> bool:
        return not self.requested
