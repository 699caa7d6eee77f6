"""What acts in an evaluation: a trained policy, the open-loop PD baseline, or a solo policy
applied to each agent on its own (the InterMimic-style baseline).

An actor maps a scene and its per-agent observations ``{agent: (D,)}`` to actions ``{agent:
(A,)}``. Policies see observations the way they were trained: normalised with the run's saved
``VecNormalize`` statistics and, for self-play policies, as the Dict ``{"obs": own + one-hot,
"state": scene state}``.
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy

from sb3_synagent.envs.config import ActionConvention
from sb3_synagent.envs.coop_env import CoopManipulationEnv
from sb3_synagent.policies.frozen import ObsNormalizer
from sb3_synagent.wrappers.selfplay import slot_observations


class ReferencePD:
    """Open-loop PD tracking: every PD target is the next reference joint angle."""

    name = "reference PD"

    def __call__(
        self, env: CoopManipulationEnv, obs: dict[str, np.ndarray]
    ) -> dict[str, np.ndarray]:
        act = env.reference_action()
        return {a: act[i] for i, a in enumerate(env.possible_agents)}


class ZeroAction:
    """Every action 0: in absolute mode the hinge ranges' centres (or ``absolute_scale``'s
    centres), in residual mode open-loop PD tracking of the reference."""

    def __init__(self, name: str = "zero action"):
        self.name = name

    def __call__(
        self, env: CoopManipulationEnv, obs: dict[str, np.ndarray]
    ) -> dict[str, np.ndarray]:
        shape = env.action_space(env.possible_agents[0]).shape
        return {a: np.zeros(shape, np.float32) for a in env.possible_agents}


class PolicyActor:
    """A trained SB3 policy acting every agent of the scene (deterministic actions).

    A policy with a Dict observation space (trained on the self-play VecEnv) gets each agent's
    ``{"obs": own + one-hot id, "state": scene state}``; a Box policy (trained alone) gets the
    agent's own observation, so a solo policy applied to a two-agent scene is the
    InterMimic-style baseline: each agent acted on its own, never trained jointly. A Box policy
    whose action is every agent's (a centralised policy) gets all agents' observations joined.
    A policy trained in another action mode or scale (``convention``: its own) has its actions
    converted: the PD targets it means, handed over as the scene's actions.
    """

    def __init__(
        self,
        policy: BasePolicy,
        normalizer: ObsNormalizer | None = None,
        name: str = "policy",
        convention: ActionConvention | None = None,
    ):
        self.policy = policy.eval()
        self.normalizer = normalizer
        self.name = name
        self.dict_obs = isinstance(policy.observation_space, spaces.Dict)
        self.convention = convention

    def _joint(self, env: CoopManipulationEnv) -> bool:
        """Whether one action of the policy drives every agent (a centralised policy)."""
        n = len(env.possible_agents)
        per_agent = env.action_space(env.possible_agents[0]).shape[0]
        return n > 1 and self.policy.action_space.shape[0] == n * per_agent  # type: ignore[index]

    def observations(self, env: CoopManipulationEnv, obs: dict[str, np.ndarray]):
        if not self.dict_obs:
            own = np.stack([obs[a] for a in env.possible_agents]).astype(np.float32)
            if self._joint(env):
                own = own.reshape(1, -1)
            return own if self.normalizer is None else self.normalizer(own)
        slots = {k: np.ascontiguousarray(v) for k, v in slot_observations(env, obs).items()}
        if self.normalizer is not None:
            slots["obs"] = self.normalizer(slots["obs"])
        return slots

    def __call__(
        self, env: CoopManipulationEnv, obs: dict[str, np.ndarray]
    ) -> dict[str, np.ndarray]:
        with torch.no_grad():
            act, _ = self.policy.predict(self.observations(env, obs), deterministic=True)
        act = np.asarray(act).reshape(len(env.possible_agents), -1)
        if self.convention is not None:  # trained in another action mode: its PD targets
            act = env.convert_actions(act, self.convention)
        return {a: act[i] for i, a in enumerate(env.possible_agents)}
