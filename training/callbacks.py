"""SB3 callbacks for training: named episode scalars (`charts/...`) and a plain tqdm progress bar."""

from __future__ import annotations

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
