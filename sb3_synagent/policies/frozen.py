"""A trained policy frozen for acting beside another: its weights fixed, its observations
normalised with its own saved statistics.

Teachers (Stage II, III) and evaluation actors both need this: a policy trained under
``VecNormalize`` must see observations transformed with the statistics saved with it, not with
those of the run that uses it. :class:`ObsNormalizer` is that transform (``VecNormalize``'s,
from a ``vecnormalize.npz``); :class:`FrozenPolicy` its pairing with a policy, answering mean
actions for batches of raw observations.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy

from sb3_synagent.common.normstats import read_obs_stats, read_settings
from sb3_synagent.envs.config import ActionConvention


@dataclass
class ObsNormalizer:
    """``VecNormalize``'s observation transform with saved statistics (one key)."""

    mean: np.ndarray
    var: np.ndarray
    clip: float = 10.0
    epsilon: float = 1e-8

    @classmethod
    def load(cls, path: str | Path, key: str = "") -> ObsNormalizer:
        """From a checkpoint's ``vecnormalize.npz`` (``key`` = the Dict key, or '' for a Box),
        with the clip and epsilon the run was normalised with."""
        mean, var, _ = read_obs_stats(path, key)
        settings = read_settings(path)
        return cls(mean, var, settings["clip_obs"], settings["epsilon"])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.clip(
            (x - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip, self.clip
        ).astype(np.float32)


class FrozenPolicy:
    """A policy that acts but never learns: eval mode, no gradients, its own normaliser.

    :param policy: an SB3 actor-critic policy on Box or Dict (``{"obs", ...}``) observations
    :param normalizer: applied to the ``"obs"`` rows (or the Box observation) before acting
    :param name: for messages and logs
    :param convention: its actions' mode and scales where they differ from the student's
        (None: the same); the student's scene converts them (``convert_actions``)
    :param id_columns: a Box (one-agent) policy reading self-play slots: the slot's one-hot
        id columns after its own observation, left out (a slot is ``own + id_columns`` wide);
        any other width is refused
    :param device: the torch device it acts on (its weights are moved there; answers come
        back as numpy arrays)
    """

    def __init__(
        self,
        policy: ActorCriticPolicy,
        normalizer: ObsNormalizer | None = None,
        name: str = "",
        convention: ActionConvention | None = None,
        id_columns: int = 0,
        device: str | th.device = "cpu",
    ):
        self.device = th.device(device)
        self.policy = policy.to(self.device).eval()
        self.id_columns = int(id_columns)
        for p in self.policy.parameters():
            p.requires_grad_(False)
        self.normalizer = normalizer
        self.name = name or type(policy).__name__
        self.convention = convention
        space = policy.observation_space
        self.dict_obs = isinstance(space, spaces.Dict)
        box = space["obs"] if self.dict_obs else space  # type: ignore[index]
        self.obs_dim = int(np.prod(box.shape or ()))

    def _inputs(self, obs: np.ndarray, state: np.ndarray | None) -> Any:
        own = np.asarray(obs, np.float32)
        extra = 0 if self.dict_obs else self.id_columns
        if own.shape[1] != self.obs_dim + extra:
            ids = f" + {extra} id columns" if extra else ""
            raise ValueError(
                f"{self.name}: observations of width {own.shape[1]}, the policy reads "
                f"{self.obs_dim}{ids}: it was trained on another observation (terms, body, "
                "hands) than this scene hands out"
            )
        if self.dict_obs:
            x = own if self.normalizer is None else self.normalizer(own)
            out = {"obs": th.as_tensor(x, device=self.device)}  # an actor reads "obs" only
            if state is not None:
                out["state"] = th.as_tensor(np.asarray(state, np.float32), device=self.device)
            return out
        own = own[:, : self.obs_dim]  # a solo policy: the own observation without the id
        x = own if self.normalizer is None else self.normalizer(own)
        return th.as_tensor(x, device=self.device)

    def mean_actions(self, obs: np.ndarray, state: np.ndarray | None = None) -> np.ndarray:
        """``(B, A)`` deterministic actions (the Gaussian's mean, unclipped: the label a
        student learns; the scene clips what it executes) for raw ``obs`` ``(B, D)`` (a
        self-play slot's ``"obs"``, or a one-agent observation; with ``id_columns`` a slot's
        own observation and id, the id left out)."""
        policy = self.policy
        with th.no_grad():
            inputs = self._inputs(obs, state)
            own = getattr(policy, "mean_actions", None)  # a cVAE: z at its posterior mean
            if own is not None:
                return own(inputs).cpu().numpy()
            if isinstance(policy.action_dist, DiagGaussianDistribution):
                # the Gaussian's mean is the action head's output: no distribution built
                features = BasePolicy.extract_features(policy, inputs, policy.pi_features_extractor)
                latent = policy.mlp_extractor.forward_actor(features)
                return policy.action_net(latent).cpu().numpy()
            dist = policy.get_distribution(inputs)
            return dist.get_actions(deterministic=True).cpu().numpy()
