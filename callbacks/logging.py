"""Episode means of every reward factor and deviation the environment reports.

The environments put each reward factor (``reward/<name>``) and deviation (``dev/<name>``) in
every step's ``info``. :class:`EpisodeTerms` averages each over every finished episode of a
rollout and logs the mean over the last ``window`` episodes as ``rollout/reward_<name>`` and
``rollout/dev_<name>`` (``progress.csv`` and TensorBoard), beside SB3's ``rollout/ep_rew_mean``.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

PREFIXES = {"reward/": "rollout/reward_", "dev/": "rollout/dev_"}


class EpisodeTerms(BaseCallback):
    """:param window: episodes the logged means cover (SB3's ``stats_window_size``)"""

    def __init__(self, window: int = 100, verbose: int = 0):
        super().__init__(verbose)
        self.window = window
        self._sums: list[dict[str, float]] = []
        self._counts: np.ndarray = np.zeros(0, int)
        self.episodes: dict[str, deque] = {}

    def _on_training_start(self) -> None:
        n = self.training_env.num_envs
        self._sums = [{} for _ in range(n)]
        self._counts = np.zeros(n, int)

    def _on_step(self) -> bool:
        infos, dones = self.locals["infos"], self.locals["dones"]
        for i, info in enumerate(infos):
            sums = self._sums[i]
            for key, value in info.items():
                if key.startswith(("reward/", "dev/")):
                    sums[key] = sums.get(key, 0.0) + float(value)
            self._counts[i] += 1
            if dones[i]:
                count = max(int(self._counts[i]), 1)
                for key, total in sums.items():
                    self.episodes.setdefault(key, deque(maxlen=self.window)).append(total / count)
                self._sums[i], self._counts[i] = {}, 0
        return True

    def _on_rollout_end(self) -> None:
        for key, values in self.episodes.items():
            if values:
                prefix = next(p for p in PREFIXES if key.startswith(p))
                name = PREFIXES[prefix] + key[len(prefix) :]
                self.logger.record(name, float(np.mean(values)))
