"""A trained policy acting: the one class teachers (Stage II, III) and evaluations use.

A policy trained under ``VecNormalize`` must see observations transformed with the statistics
saved with it, not with those of the run that uses it: :class:`ObsNormalizer` is that
transform (``VecNormalize``'s, from a ``vecnormalize.npz``, with its saved clip and epsilon);
:class:`PolicyActor` pairs it with a policy.

One convention: a policy's action is its deterministic action, the Gaussian's mean (for the
cVAE at the posterior mean of z). :meth:`PolicyActor.mean_actions` answers it as it is, the
label a student learns (InterMimic's BC label is the teacher's mean); what a scene executes
(:meth:`PolicyActor.__call__`) is that mean clipped to the policy's action space, as SB3's
``predict`` and our rollout clip what they execute, then converted where the policy was
trained in another action mode.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import BasePolicy

from sb3_synagent.common.normstats import read_obs_stats, read_settings
from sb3_synagent.envs.config import ActionConvention
from sb3_synagent.policies.protocols import NoisePolicy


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


class PolicyActor:
    """A trained SB3 policy acting, never learning (answers come from ``torch.no_grad``).

    Observations it reads: a policy with a Dict observation space (trained on the self-play
    VecEnv) gets each agent's slot ``{"obs": own + one-hot id, "state": scene state, ...}``
    (and the ``"condition"`` group a cVAE reads); a Box policy trained alone gets the agent's
    own observation, so a solo policy applied to a two-agent scene is the InterMimic-style
    baseline (each agent acted on its own, never trained jointly); a Box policy whose action
    is every agent's (a centralised policy) gets all agents' observations joined.

    :param policy: an SB3 actor-critic policy on Box or Dict observations
    :param normalizer: applied to the ``"obs"`` rows (or the Box observation) before acting
    :param name: for messages, logs and tables
    :param convention: its actions' mode and scales where they differ from the scene's or the
        student's (None: the same); the scene converts them (``convert_actions``)
    :param id_columns: a Box (one-agent) policy reading self-play slot rows: the slot's
        one-hot id columns after its own observation, left out (a row is ``own +
        id_columns`` wide); any other width is refused
    :param device: the torch device it acts on (its weights moved there; None: where they
        are, for a policy still training); answers come back as numpy arrays
    """

    def __init__(
        self,
        policy: BasePolicy,
        normalizer: ObsNormalizer | None = None,
        name: str = "",
        convention: ActionConvention | None = None,
        id_columns: int = 0,
        device: str | th.device | None = None,
    ):
        self.policy = policy if device is None else policy.to(th.device(device))
        self.policy.set_training_mode(False)
        self.device = self.policy.device
        self.normalizer = normalizer
        self.name = name or type(policy).__name__
        self.convention = convention
        self.id_columns = int(id_columns)
        space = policy.observation_space
        self.dict_obs = isinstance(space, spaces.Dict)
        box = space["obs"] if self.dict_obs else space  # type: ignore[index]
        self.obs_dim = int(np.prod(box.shape or ()))

    def _inputs(self, obs: np.ndarray, state: np.ndarray | None, groups: dict) -> Any:
        own = np.asarray(obs, np.float32)
        extra = 0 if self.dict_obs else self.id_columns
        if own.shape[1] != self.obs_dim + extra:
            ids = f" + {extra} id columns" if extra else ""
            raise ValueError(
                f"{self.name}: observations of width {own.shape[1]}, the policy reads "
                f"{self.obs_dim}{ids}: it was trained on another observation (terms, body, "
                "hands) than this scene hands out"
            )
        tensor = self._tensor
        if self.dict_obs:
            x = own if self.normalizer is None else self.normalizer(own)
            out = {"obs": tensor(x)}
            if state is not None:
                out["state"] = tensor(state)
            read = self.policy.observation_space.spaces  # type: ignore[attr-defined]
            out.update({k: tensor(v) for k, v in groups.items() if k in read and v is not None})
            return out
        own = own[:, : self.obs_dim]  # a solo policy: the own observation without the id
        return tensor(own if self.normalizer is None else self.normalizer(own))

    def _tensor(self, x: np.ndarray) -> th.Tensor:
        # contiguous and writable (a slot's state is a broadcast view of the scene's)
        return th.as_tensor(np.ascontiguousarray(x, np.float32), device=self.device)

    def mean_actions(
        self, obs: np.ndarray, state: np.ndarray | None = None, **groups: np.ndarray
    ) -> np.ndarray:
        """``(B, A)`` deterministic actions, unclipped (the label a student learns), for raw
        ``obs`` ``(B, D)``: self-play slot rows (and ``state``, and the other groups a Dict
        policy reads, e.g. ``condition``), or one-agent observations (with ``id_columns``
        slot rows, the id left out)."""
        policy: Any = self.policy  # an actor-critic: its heads read by name
        with th.no_grad():
            inputs = self._inputs(obs, state, groups)
            if isinstance(policy, NoisePolicy):  # a cVAE: z at its posterior mean
                return policy.mean_actions(inputs).cpu().numpy()
            if isinstance(policy.action_dist, DiagGaussianDistribution):
                # the Gaussian's mean is the action head's output: no distribution built
                features = BasePolicy.extract_features(policy, inputs, policy.pi_features_extractor)
                latent = policy.mlp_extractor.forward_actor(features)
                return policy.action_net(latent).cpu().numpy()
            dist = policy.get_distribution(inputs)
            return dist.get_actions(deterministic=True).cpu().numpy()

    def executed(self, means: np.ndarray) -> np.ndarray:
        """What a scene executes of these means: clipped to the policy's action space (or
        unscaled, for a squashing policy), as SB3's ``predict`` does."""
        space = self.policy.action_space
        if not isinstance(space, spaces.Box):
            return means
        if self.policy.squash_output:
            return self.policy.unscale_action(means)
        return np.clip(means, space.low, space.high)

    def _joint(self, env) -> bool:
        """Whether one action of the policy drives every agent (a centralised policy)."""
        n = len(env.possible_agents)
        per_agent = env.action_space(env.possible_agents[0]).shape[0]
        return n > 1 and self.policy.action_space.shape[0] == n * per_agent  # type: ignore[index]

    def __call__(self, env, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The scene's actions ``{agent: (A,)}`` for its observations ``{agent: (D,)}``."""
        from sb3_synagent.wrappers.selfplay import slot_observations

        agents = env.possible_agents
        if self.dict_obs:
            slots = slot_observations(env, obs)
            groups = {k: v for k, v in slots.items() if k not in ("obs", "state")}
            means = self.mean_actions(slots["obs"], slots["state"], **groups)
        else:
            own = np.stack([obs[a] for a in agents]).astype(np.float32)
            means = self.mean_actions(own.reshape(1, -1) if self._joint(env) else own)
        act = self.executed(means).reshape(len(agents), -1)
        if self.convention is not None:  # trained in another action mode: its PD targets
            act = env.convert_actions(act, self.convention)
        return {a: act[i] for i, a in enumerate(agents)}
