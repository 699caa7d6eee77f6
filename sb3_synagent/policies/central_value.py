"""``CentralValuePolicy``: the actor sees an agent's own observation, the critic that or more.

For the self-play ``VecEnv``'s Dict observations (``"obs"``: own observation + agent id,
``"state"``: the scene's global state). ``critic_obs="local"`` is the paper's form: one critic
shared by all agents on their own observations, its loss averaged over agents (every slot is a
sample). ``critic_obs="global"`` is classic MAPPO: the critic also reads ``"state"``. The actor
never reads ``"state"``, so a trained actor runs on one agent's observation alone.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from torch import nn

CRITIC_OBS = {"local": ("obs",), "global": ("obs", "state")}


class KeysExtractor(BaseFeaturesExtractor):
    """Concatenates the chosen keys of a Dict observation (each flattened)."""

    def __init__(self, observation_space: spaces.Dict, keys: tuple[str, ...] = ("obs",)):
        missing = [k for k in keys if k not in observation_space.spaces]
        if missing:
            raise KeyError(
                f"observation has no key '{missing[0]}' (it has "
                f"{', '.join(observation_space.spaces)}); use SelfPlayVecEnv"
            )
        dim = sum(int(th.tensor(observation_space[k].shape).prod()) for k in keys)
        super().__init__(observation_space, features_dim=dim)
        self.keys = tuple(keys)

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        return th.cat([th.flatten(observations[k], 1) for k in self.keys], dim=1)


class SplitMlpExtractor(nn.Module):
    """Separate actor and critic MLPs on inputs of different widths."""

    def __init__(
        self,
        pi_dim: int,
        vf_dim: int,
        net_arch: dict[str, list[int]] | list[int],
        activation_fn: type[nn.Module],
    ):
        super().__init__()
        pi = net_arch.get("pi", []) if isinstance(net_arch, dict) else net_arch
        vf = net_arch.get("vf", []) if isinstance(net_arch, dict) else net_arch
        self.policy_net = nn.Sequential(*create_mlp(pi_dim, -1, list(pi), activation_fn))
        self.value_net = nn.Sequential(*create_mlp(vf_dim, -1, list(vf), activation_fn))
        self.latent_dim_pi = pi[-1] if pi else pi_dim
        self.latent_dim_vf = vf[-1] if vf else vf_dim

    def forward(self, features: tuple[th.Tensor, th.Tensor]) -> tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features[0]), self.forward_critic(features[1])

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        return self.policy_net(features)

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        return self.value_net(features)


class CentralValuePolicy(ActorCriticPolicy):
    """Actor on ``actor_keys`` (default ``"obs"``; Stage III's plain-MLP student also reads
    ``"condition"``); critic on ``"obs"`` (``critic_obs="local"``) or ``"obs"`` + ``"state"``
    (``"global"``). Other arguments as SB3's ``MultiInputPolicy``."""

    def __init__(
        self,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        lr_schedule,
        critic_obs: str = "local",
        actor_keys: tuple[str, ...] | list[str] = ("obs",),
        **kwargs: Any,
    ):
        if critic_obs not in CRITIC_OBS:
            raise ValueError(f"critic_obs must be one of {sorted(CRITIC_OBS)}, got {critic_obs!r}")
        if not isinstance(observation_space, spaces.Dict):
            raise TypeError(
                "CentralValuePolicy needs Dict observations {'obs', 'state'} "
                "(wrap the scenes in SelfPlayVecEnv)"
            )
        if "state" in actor_keys:
            raise ValueError("actor_keys must not hold 'state': the actor acts on one agent")
        self.critic_obs = critic_obs
        self.actor_keys = tuple(actor_keys)
        kwargs["share_features_extractor"] = False
        kwargs["features_extractor_class"] = KeysExtractor
        kwargs["features_extractor_kwargs"] = {"keys": self.actor_keys}
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def _build_mlp_extractor(self) -> None:
        self.vf_features_extractor = KeysExtractor(
            self.observation_space,  # type: ignore[arg-type]
            CRITIC_OBS[self.critic_obs],
        )
        self.mlp_extractor = SplitMlpExtractor(  # type: ignore[assignment]
            self.pi_features_extractor.features_dim,
            self.vf_features_extractor.features_dim,
            self.net_arch,
            self.activation_fn,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["critic_obs"] = self.critic_obs
        if self.actor_keys != ("obs",):
            data["actor_keys"] = list(self.actor_keys)
        for key in (
            "features_extractor_class",
            "features_extractor_kwargs",
            "share_features_extractor",
        ):
            data.pop(key, None)
        return data
