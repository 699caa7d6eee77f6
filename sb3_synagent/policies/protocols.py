"""The contract of a policy that keeps per-sample sampling noise, as a ``typing.Protocol``.

A policy whose actions depend on noise drawn inside it (the cVAE's latent: ``z = mu +
sigma * eps``) only gives exact PPO ratios when the update re-evaluates each sample with the
noise it was acted with. Like ``RecurrentPPO``'s ``lstm_states``, that noise is passed
explicitly: the rollout asks :meth:`NoisePolicy.sample_noise`, stores the draws as rollout
extras named by :meth:`NoisePolicy.noise_shapes`, and the update hands them back to
:meth:`NoisePolicy.distribution_and_values`. The policy's own loss terms (the KL) come back by
name, each weighted by :meth:`NoisePolicy.loss_term_weight`, which refuses a name it does not
define. Our algorithms (:mod:`~sb3_synagent.algos.base`) check a policy against this protocol
with ``isinstance``, never by attribute names.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import torch as th
from stable_baselines3.common.distributions import Distribution


@runtime_checkable
class NoisePolicy(Protocol):
    def noise_shapes(self) -> dict[str, tuple[int, ...]]:
        """Name -> per-sample shape of the noise the rollout must keep."""
        ...

    def sample_noise(self, n: int) -> dict[str, th.Tensor]:
        """Fresh noise for ``n`` samples, one tensor per name of :meth:`noise_shapes`."""
        ...

    def distribution_and_values(
        self, obs: Any, noise: dict[str, th.Tensor] | None
    ) -> tuple[Distribution, th.Tensor, dict[str, th.Tensor]]:
        """The action distribution for the given ``noise`` (None: the deterministic point,
        no noise), the values and the policy's loss terms by name (scalar tensors)."""
        ...

    def mean_actions(self, obs: Any) -> th.Tensor:
        """The deterministic actions: the noise at its deterministic point, the action mean
        (what a trained policy acting answers)."""
        ...

    def loss_term_weight(self, name: str, timesteps: float) -> float:
        """The weight of loss term ``name`` after ``timesteps`` environment steps; an unknown
        name is a ``KeyError`` naming the known ones."""
        ...
