"""``CVAEPolicy``: the trajectory-conditioned actor of Stage III, a conditional VAE.

The actor reads two observation groups of a slot: ``"obs"`` (its deployable observation:
agent state, object state, interaction graph, and the agent id) and ``"condition"`` (the
next T object positions; the env's ``condition_terms``). An **encoder** q(z | obs,
condition) gives ``(mu, logvar)`` of a latent ``z`` (log-variance clamped to
``logvar_clamp``); a **decoder** maps ``z`` and ``"obs"`` (never the condition) to the
action mean; the action noise is SB3's diagonal Gaussian (``log_std``, learned unless
``fixed_std``). The **prior** is N(0, I) (``prior="standard"``) or learned, p(z | obs)
(``"learned"``: a small MLP, PULSE's form). The critic is
:class:`~sb3_synagent.policies.CentralValuePolicy`'s (on ``"obs"``, or with ``"state"``).

Exact PPO ratios: the latent's sampling noise ``eps`` (``z = mu + exp(logvar / 2) * eps``) is a
per-sample rollout extra (:meth:`noise_shapes`, :meth:`sample_noise`): the rollout stores the
``eps`` it drew and the update recomputes the action distribution with the same ``eps``
(:meth:`distribution_and_values`), so the ratio of an unchanged policy is exactly 1.
Deterministic acting (``predict(deterministic=True)``) takes ``z`` = the posterior mean and
the action mean; otherwise ``z`` and the action are sampled.

The KL term (to the prior, summed over latent dims, batch mean) is returned as a policy term
``"kl"``; its weight ramps linearly from ``kl_coef[0]`` to ``kl_coef[1]`` over the timesteps
``kl_window`` (before: the first, after: the last; PULSE lowers it, MaskedMimic raises it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import create_mlp
from torch import nn

from sb3_synagent.policies.central_value import CentralValuePolicy, SplitMlpExtractor

PRIORS = ("standard", "learned")
NOISE = "z_noise"


def gaussian_kl(
    mu: th.Tensor, logvar: th.Tensor, prior_mu: th.Tensor | None, prior_logvar: th.Tensor | None
) -> th.Tensor:
    """``(B,)`` KL(N(mu, exp(logvar)) || prior), summed over the last dim; the prior N(0, I)
    when ``prior_mu`` is None."""
    if prior_mu is None or prior_logvar is None:
        return 0.5 * (mu**2 + logvar.exp() - 1.0 - logvar).sum(-1)
    return 0.5 * (
        prior_logvar - logvar + (logvar.exp() + (mu - prior_mu) ** 2) / prior_logvar.exp() - 1.0
    ).sum(-1)


def ramp(step: float, start: float, end: float, window: tuple[float, float]) -> float:
    """``start`` before ``window[0]``, ``end`` after ``window[1]``, linear in between."""
    t0, t1 = window
    if step <= t0:
        return float(start)
    if step >= t1:
        return float(end)
    return float(start + (end - start) * (step - t0) / (t1 - t0))


class CVAEPolicy(CentralValuePolicy):
    """:param latent_dim: size of ``z``
    :param encoder_arch: hidden layers of the encoder (its head outputs ``mu`` and ``logvar``)
    :param net_arch: as SB3's: ``pi`` is the decoder's hidden layers, ``vf`` the critic's
    :param prior: ``"standard"`` (N(0, I)) or ``"learned"`` (p(z | obs))
    :param prior_arch: hidden layers of the learned prior
    :param logvar_clamp: ``(low, high)`` clamp of both log-variances
    :param kl_coef: the KL weight's ``(start, end)``
    :param kl_window: timesteps ``(t0, t1)`` over which it ramps from start to end
    :param fixed_std: keep ``log_std`` at ``log_std_init`` (not trained)
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        lr_schedule,
        latent_dim: int = 32,
        encoder_arch: list[int] | tuple[int, ...] = (256, 256),
        prior: str = "standard",
        prior_arch: list[int] | tuple[int, ...] = (256,),
        logvar_clamp: tuple[float, float] | list[float] = (-5.0, 2.0),
        kl_coef: tuple[float, float] | list[float] = (0.01, 0.01),
        kl_window: tuple[float, float] | list[float] = (0.0, 1.0),
        fixed_std: bool = False,
        **kwargs: Any,
    ):
        if prior not in PRIORS:
            raise ValueError(f"prior must be one of {list(PRIORS)}, got {prior!r}")
        if latent_dim < 1:
            raise ValueError(f"latent_dim must be >= 1, got {latent_dim}")
        low, high = (float(v) for v in logvar_clamp)
        if not low < high:
            raise ValueError(f"logvar_clamp must be (low, high), low < high, got {logvar_clamp}")
        t0, t1 = (float(v) for v in kl_window)
        if not 0 <= t0 < t1:
            raise ValueError(f"kl_window must be (t0, t1) with 0 <= t0 < t1, got {kl_window}")
        if min(kl_coef) < 0:
            raise ValueError(f"kl_coef must be >= 0, got {kl_coef}")
        if (
            not isinstance(observation_space, spaces.Dict)
            or "condition" not in observation_space.spaces
        ):
            raise KeyError(
                "CVAEPolicy needs the observation groups 'obs' and 'condition' (the env's "
                "condition_terms, e.g. ['trajectory'], on the self-play VecEnv)"
            )
        self._obs_width = int(np.prod(observation_space["obs"].shape or ()))
        self._condition_width = int(np.prod(observation_space["condition"].shape or ()))
        self.latent_dim = int(latent_dim)
        self.encoder_arch = [int(v) for v in encoder_arch]
        self.prior = prior
        self.prior_arch = [int(v) for v in prior_arch]
        self.logvar_clamp = (low, high)
        self.kl_coef = (float(kl_coef[0]), float(kl_coef[1]))
        self.kl_window = (t0, t1)
        self.fixed_std = bool(fixed_std)
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)
        if self.fixed_std:
            self.log_std.requires_grad_(False)

    # -- networks --------------------------------------------------------------------------
    def _build_mlp_extractor(self) -> None:
        super()._build_mlp_extractor()  # the critic (and a decoder of the wrong width)
        act = self.activation_fn
        deploy = self._obs_width
        pi = self.net_arch.get("pi", []) if isinstance(self.net_arch, dict) else self.net_arch
        vf_dim = self.vf_features_extractor.features_dim
        self.mlp_extractor = SplitMlpExtractor(  # type: ignore[assignment]
            self.latent_dim + deploy, vf_dim, {"pi": list(pi), "vf": self._vf_arch()}, act
        )
        self.encoder = nn.Sequential(
            *create_mlp(
                self._obs_width + self._condition_width, 2 * self.latent_dim, self.encoder_arch, act
            )
        )
        self.prior_net = (
            nn.Sequential(*create_mlp(deploy, 2 * self.latent_dim, self.prior_arch, act))
            if self.prior == "learned"
            else None
        )

    def _vf_arch(self) -> list[int]:
        return list(self.net_arch.get("vf", [])) if isinstance(self.net_arch, dict) else []

    # -- the latent ------------------------------------------------------------------------
    def noise_shapes(self) -> dict[str, tuple[int, ...]]:
        """The per-sample rollout extras this policy's sampling needs (the latent's noise)."""
        return {NOISE: (self.latent_dim,)}

    def sample_noise(self, n: int) -> dict[str, th.Tensor]:
        """Fresh latent noise for ``n`` samples (torch's generator, as SB3's action noise)."""
        return {NOISE: th.randn(n, self.latent_dim, device=self.device)}

    def actor_features(self, obs: Any) -> tuple[th.Tensor, th.Tensor]:
        """The actor's inputs: ``"obs"`` (preprocessed, flattened) and ``"condition"``."""
        own = BasePolicy.extract_features(self, obs, self.pi_features_extractor)
        return own, th.flatten(obs["condition"].float(), 1)

    def posterior(self, own: th.Tensor, condition: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """``(mu, logvar)`` of q(z | obs, condition), the log-variance clamped."""
        mu, logvar = self.encoder(th.cat([own, condition], -1)).chunk(2, dim=-1)
        return mu, logvar.clamp(*self.logvar_clamp)

    def prior_params(self, own: th.Tensor) -> tuple[th.Tensor | None, th.Tensor | None]:
        """``(mu, logvar)`` of the learned prior p(z | obs), or ``(None, None)`` for N(0, I)."""
        if self.prior_net is None:
            return None, None
        mu, logvar = self.prior_net(own).chunk(2, dim=-1)
        return mu, logvar.clamp(*self.logvar_clamp)

    def kl_weight(self, timesteps: float) -> float:
        """The KL term's weight after ``timesteps`` environment steps."""
        return ramp(timesteps, *self.kl_coef, self.kl_window)

    def loss_term_weight(self, name: str, timesteps: float) -> float:
        """:class:`~sb3_synagent.policies.protocols.NoisePolicy`'s weight of a loss term: the
        KL's schedule for ``"kl"``, its only term."""
        if name != "kl":
            raise KeyError(f"CVAEPolicy has no loss term {name!r} (its terms: kl)")
        return self.kl_weight(timesteps)

    # -- acting ----------------------------------------------------------------------------
    def _actor(self, obs: Any, noise: th.Tensor | None):
        own, condition = self.actor_features(obs)
        mu, logvar = self.posterior(own, condition)
        z = mu if noise is None else mu + (0.5 * logvar).exp() * noise
        latent = self.mlp_extractor.forward_actor(th.cat([z, own], -1))
        dist = self._get_action_dist_from_latent(latent)
        prior_mu, prior_logvar = self.prior_params(own)
        return dist, gaussian_kl(mu, logvar, prior_mu, prior_logvar)

    def distribution_and_values(
        self, obs: Any, noise: dict[str, th.Tensor] | None = None
    ) -> tuple[Distribution, th.Tensor, dict[str, th.Tensor]]:
        """The action distribution for the stored latent noise ``noise["z_noise"]`` (None:
        the posterior mean), the values and the policy's terms (``"kl"``: batch mean)."""
        if noise is not None and NOISE not in noise:
            raise KeyError(f"CVAEPolicy: no {NOISE!r} among the noise given ({sorted(noise)})")
        dist, kl = self._actor(obs, None if noise is None else noise[NOISE])
        values = self.predict_values(obs)
        return dist, values, {"kl": kl.mean()}

    def mean_actions(self, obs: Any) -> th.Tensor:
        """The deterministic action: z = the posterior mean, the action mean."""
        return self._actor(obs, None)[0].get_actions(deterministic=True)

    def get_distribution(self, obs: Any) -> Distribution:
        """The action distribution at the posterior mean of z."""
        return self._actor(obs, None)[0]

    def _predict(self, observation: Any, deterministic: bool = False) -> th.Tensor:
        noise = None if deterministic else self.sample_noise(self._batch(observation))[NOISE]
        return self._actor(observation, noise)[0].get_actions(deterministic=deterministic)

    def forward(self, obs: Any, deterministic: bool = False):
        noise = None if deterministic else self.sample_noise(self._batch(obs))[NOISE]
        dist, _ = self._actor(obs, noise)
        actions = dist.get_actions(deterministic=deterministic)
        return actions, self.predict_values(obs), dist.log_prob(actions)

    def evaluate_actions(
        self, obs: Any, actions: th.Tensor, noise: dict[str, th.Tensor] | None = None
    ):
        """SB3's API for PPO's ratios, with the latent noise each action was sampled with
        (``noise``, as ``RecurrentPPO`` passes its ``lstm_states``): without it the ratios
        would be wrong, so it is refused."""
        if noise is None:
            raise ValueError(
                "CVAEPolicy.evaluate_actions needs the latent noise each action was sampled "
                f"with (noise={{{NOISE!r}: ...}}); SB3's PPO does not keep it: train this "
                "policy with sb3_synagent's MAPPO or DAggerPPO"
            )
        dist, _, _ = self.distribution_and_values(obs, noise)
        return self.predict_values(obs), dist.log_prob(actions), dist.entropy()

    @staticmethod
    def _batch(obs: Any) -> int:
        return len(obs["obs"] if isinstance(obs, dict) else obs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            latent_dim=self.latent_dim,
            encoder_arch=self.encoder_arch,
            prior=self.prior,
            prior_arch=self.prior_arch,
            logvar_clamp=list(self.logvar_clamp),
            kl_coef=list(self.kl_coef),
            kl_window=list(self.kl_window),
            fixed_std=self.fixed_std,
        )
        return data
