"""Train-to-filter: drop the clips a policy cannot learn to track, between training rounds.

When training starts (the policy as trained so far) and then every ``round_steps``
environment steps, the current policy tracks each clip of the pool from frame 0; clips whose
episode length is below the pool's mean are dropped and the training scenes sample only the
kept ones (``env_method("set_clips", kept)``). Training stops when the pool's mean episode
length changes by less than ``tolerance`` steps from one round to the next, or after
``max_rounds`` rounds (the first included). ``rounds`` records every round: lengths, mean,
what was dropped and why.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_synagent.callbacks.evaluation import live_actor
from sb3_synagent.envs import make_scene
from sb3_synagent.eval.imitation import eval_kwargs, run_episode


class TrainToFilter(BaseCallback):
    """:param env_id: the training scene; ``env_kwargs`` its options
    :param clips: the starting pool (the scene's clips when None)
    :param round_steps: environment steps between filtering rounds
    :param tolerance: stop when the mean episode length moves less than this (steps)
    :param max_rounds: at most this many filtering rounds
    :param min_clips: never keep fewer clips than this (the longest ones are kept)"""

    def __init__(
        self,
        env_id: str,
        env_kwargs: dict[str, Any],
        round_steps: int,
        clips: list[str] | None = None,
        tolerance: float = 1.0,
        max_rounds: int = 5,
        min_clips: int = 1,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        if round_steps < 1 or max_rounds < 1 or min_clips < 1:
            raise ValueError("round_steps, max_rounds and min_clips must be at least 1")
        self.env_id, self.env_kwargs = env_id, eval_kwargs(env_kwargs)
        self.round_steps, self.tolerance = round_steps, tolerance
        self.max_rounds, self.min_clips = max_rounds, min_clips
        self.pool = list(clips) if clips else None
        self.rounds: list[dict] = []
        self.settled = False
        self._env = None
        self._last = 0
        self._go_on = True

    def _init_callback(self) -> None:
        self._env = make_scene(self.env_id, **self.env_kwargs)
        if self.pool is None:
            self.pool = list(self._env.clip_names)
        self._last = self.model.num_timesteps

    def filter_round(self) -> bool:
        """Evaluate the pool, drop the short clips; False once the mean has settled."""
        actor = live_actor(self.model)
        lengths = {c: run_episode(self._env, actor, c).length for c in self.pool}
        mean = float(np.mean(list(lengths.values())))
        previous = self.rounds[-1]["mean_length"] if self.rounds else None
        order = sorted(self.pool, key=lambda c: -lengths[c])
        kept = [c for c in order if lengths[c] >= mean] or order[:1]
        kept = kept if len(kept) >= self.min_clips else order[: self.min_clips]
        self.settled = previous is not None and abs(mean - previous) < self.tolerance
        if self.settled:
            kept = list(self.pool)  # the pool the mean settled on is the answer
        dropped = {
            c: f"episode length {lengths[c]} < mean {mean:.1f}" for c in self.pool if c not in kept
        }
        self.rounds.append(
            {
                "round": len(self.rounds) + 1,
                "timesteps": int(self.model.num_timesteps),
                "mean_length": mean,
                "lengths": lengths,
                "dropped": dropped,
                "kept": [c for c in self.pool if c in kept],
                "settled": self.settled,
            }
        )
        self.logger.record("filter/mean_length", mean)
        self.logger.record("filter/clips", len(kept))
        self.pool = [c for c in self.pool if c in kept]
        if dropped:
            self.training_env.env_method("set_clips", self.pool)
        return not self.settled and len(self.rounds) < self.max_rounds

    def _on_training_start(self) -> None:
        if not self.rounds:
            self._go_on = self.filter_round()

    def _on_step(self) -> bool:
        if self._go_on and self.model.num_timesteps - self._last >= self.round_steps:
            self._last = self.model.num_timesteps
            self._go_on = self.filter_round()
        return self._go_on

    def _on_training_end(self) -> None:
        self._env.close()
