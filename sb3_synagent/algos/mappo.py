"""MAPPO: PPO's clipped surrogate on the shared-policy slots of the self-play ``VecEnv``.

Hyperparameters keep PPO's names (zoo YAML carries over); the centralised critic comes from the
policy (:class:`~sb3_synagent.policies.CentralValuePolicy`, alias ``"CentralValuePolicy"``).
"""

from __future__ import annotations

import torch as th
from stable_baselines3.common.buffers import RolloutBufferSamples
from stable_baselines3.common.policies import ActorCriticPolicy, MultiInputActorCriticPolicy
from stable_baselines3.common.utils import FloatSchedule

from sb3_synagent.algos.base import HookedOnPolicy
from sb3_synagent.policies import CentralValuePolicy


class MAPPO(HookedOnPolicy):
    """:param clip_range: PPO's ratio clip (float or schedule); ``clip_range_vf``: optional
    clip of the value change."""

    policy_aliases = {"MlpPolicy": ActorCriticPolicy, "MultiInputPolicy": MultiInputActorCriticPolicy,
                      "CentralValuePolicy": CentralValuePolicy}

    def __init__(self, policy, env, clip_range=0.2, clip_range_vf=None, **kwargs):
        self.clip_range = clip_range
        self.clip_range_vf = clip_range_vf
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        self.clip_range = FloatSchedule(self.clip_range)
        if self.clip_range_vf is not None:
            self.clip_range_vf = FloatSchedule(self.clip_range_vf)

    def begin_update(self) -> None:
        self._clip = self.clip_range(self._current_progress_remaining)
        self._clip_vf = (None if self.clip_range_vf is None
                         else self.clip_range_vf(self._current_progress_remaining))
        self.logger.record("train/clip_range", self._clip)

    def policy_loss(self, batch: RolloutBufferSamples, advantages: th.Tensor,
                    log_prob: th.Tensor, logs: dict[str, list]) -> th.Tensor:
        ratio = th.exp(log_prob - batch.old_log_prob)
        clipped = th.clamp(ratio, 1 - self._clip, 1 + self._clip)
        logs.setdefault("clip_fraction", []).append(
            float(((ratio - 1).abs() > self._clip).float().mean()))
        return -th.min(advantages * ratio, advantages * clipped).mean()

    def value_loss(self, batch: RolloutBufferSamples, values: th.Tensor,
                   logs: dict[str, list]) -> th.Tensor:
        if self._clip_vf is not None:
            values = batch.old_values + th.clamp(values - batch.old_values, -self._clip_vf,
                                                 self._clip_vf)
        return th.nn.functional.mse_loss(batch.returns, values)
