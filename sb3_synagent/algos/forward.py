"""The first half of an SB3 actor-critic's forward pass, shared by every rollout path."""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy


def policy_latents(policy: ActorCriticPolicy, obs: Any) -> tuple[th.Tensor, th.Tensor]:
    """The actor's and the critic's latents of ``obs``, as the policy's own ``forward`` and
    ``evaluate_actions`` compute them (shared or separate feature extractors)."""
    features = policy.extract_features(obs)
    if policy.share_features_extractor:
        return policy.mlp_extractor(features)
    pi_features, vf_features = features
    return (
        policy.mlp_extractor.forward_actor(pi_features),
        policy.mlp_extractor.forward_critic(vf_features),
    )
