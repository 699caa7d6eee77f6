"""MAPPO: PPO's clipped surrogate on the shared-policy slots of the self-play ``VecEnv``.

Hyperparameters keep PPO's names (zoo YAML carries over); the centralised critic comes from the
policy (:class:`~sb3_synagent.policies.CentralValuePolicy`, alias ``"CentralValuePolicy"``).
``normalize_value=True`` is MAPPO's value normalisation: the critic's head learns returns
standardised by their running mean and variance, and its output is turned back into returns
wherever SB3 reads values (rollouts, bootstrapping), so advantages stay in reward units.
"""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy, MultiInputActorCriticPolicy
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.common.utils import FloatSchedule
from torch import nn

from sb3_synagent.algos.base import HookedOnPolicy
from sb3_synagent.algos.buffers import HookedSamples
from sb3_synagent.policies import CentralValuePolicy, CVAEPolicy


class DenormalizedValue(nn.Module):
    """A value head whose output ``v`` is read as ``v * std + mean`` of the returns."""

    mean: th.Tensor
    var: th.Tensor
    count: th.Tensor

    def __init__(self, head: nn.Module):
        super().__init__()
        self.head = head
        self.register_buffer("mean", th.zeros(()))
        self.register_buffer("var", th.ones(()))
        self.register_buffer("count", th.tensor(1e-4))

    @property
    def std(self) -> th.Tensor:
        return th.sqrt(self.var + 1e-8)

    def forward(self, x: th.Tensor) -> th.Tensor:
        return self.head(x) * self.std + self.mean

    def normalize(self, returns: th.Tensor) -> th.Tensor:
        return (returns - self.mean) / self.std

    @th.no_grad()
    def update(self, returns: th.Tensor) -> None:
        """Fold a batch of returns into the running mean and variance (parallel algorithm)."""
        n = th.tensor(float(returns.numel()))
        mean, var = returns.mean(), returns.var(unbiased=False)
        delta = mean - self.mean
        total = self.count + n
        m2 = self.var * self.count + var * n + delta**2 * self.count * n / total
        self.mean.copy_(self.mean + delta * n / total)
        self.var.copy_(m2 / total)
        self.count.copy_(total)


MAX_LOG_RATIO = 20.0


class MAPPO(HookedOnPolicy):
    """:param clip_range: PPO's ratio clip (float or schedule); ``clip_range_vf``: optional
    clip of the value change."""

    policy_aliases = {
        "MlpPolicy": ActorCriticPolicy,
        "MultiInputPolicy": MultiInputActorCriticPolicy,
        "CentralValuePolicy": CentralValuePolicy,
        "CVAEPolicy": CVAEPolicy,
    }

    def __init__(
        self,
        policy,
        env,
        clip_range: float | Schedule = 0.2,
        clip_range_vf: float | Schedule | None = None,
        normalize_value: bool = False,
        **kwargs,
    ):
        self.clip_range = clip_range
        self.clip_range_vf = clip_range_vf
        self.normalize_value = normalize_value
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.normalize_value:
            head = DenormalizedValue(self.policy.value_net).to(self.device)
            self.policy.value_net = head  # type: ignore[assignment]
            # the optimiser already holds the head's parameters (the wrapper adds buffers only)
        self._clip_schedule = FloatSchedule(self.clip_range)
        self._clip_vf_schedule = (
            None if self.clip_range_vf is None else FloatSchedule(self.clip_range_vf)
        )

    def _value_head(self) -> DenormalizedValue:
        head = self.policy.value_net
        assert isinstance(head, DenormalizedValue)
        return head

    def begin_update(self) -> None:
        if self.normalize_value:
            self._value_head().update(
                th.as_tensor(self.rollout_buffer.returns, device=self.device).flatten()
            )
        self._clip = self._clip_schedule(self._current_progress_remaining)
        self._clip_vf = (
            None
            if self._clip_vf_schedule is None
            else self._clip_vf_schedule(self._current_progress_remaining)
        )
        if self._clip_vf is not None:
            self.logger.record("train/clip_range_vf", self._clip_vf)
        self.logger.record("train/clip_range", self._clip)

    def policy_loss(
        self,
        batch: HookedSamples,
        advantages: th.Tensor,
        out: dict[str, Any],
        logs: dict[str, list],
    ) -> th.Tensor:
        # log-ratios capped at +20 (a ratio of 5e8, clipped anyway): a teacher-executed sample
        # far in the student's tail has a log-prob of -1e4, and exp of its change overflows
        ratio = th.exp(th.clamp(out["log_prob"] - batch.old_log_prob, max=MAX_LOG_RATIO))
        mask = out.get("mask")
        if mask is not None:
            if not bool(mask.any()):
                return (out["log_prob"] * 0.0).sum()  # no sample to read: a zero with a graph
            ratio, advantages = ratio[mask], advantages[mask]
        clipped = th.clamp(ratio, 1 - self._clip, 1 + self._clip)
        logs.setdefault("clip_fraction", []).append(
            float(((ratio - 1).abs() > self._clip).float().mean())
        )
        return -th.min(advantages * ratio, advantages * clipped).mean()

    def value_loss(
        self, batch: HookedSamples, values: th.Tensor, logs: dict[str, list]
    ) -> th.Tensor:
        old, returns = batch.old_values, batch.returns
        if self.normalize_value:  # the loss on the standardised scale the head learns
            norm = self._value_head().normalize
            values, old, returns = norm(values), norm(old), norm(returns)
        if self._clip_vf is not None:
            values = old + th.clamp(values - old, -self._clip_vf, self._clip_vf)
        return th.nn.functional.mse_loss(returns, values)
