"""All agents of a scene as one Gymnasium agent: the centralised-control ablation (Stage II).

One policy reads every agent's own observation (concatenated in agent order) and outputs every
agent's action (concatenated): the paper's centralised baseline, trained with plain SB3 PPO,
against which the shared-weight decentralised policy is compared. The reward is the mean of
the agents' rewards (as for the self-play slots' episode records); the episode ends as the
scene's does.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_synagent.envs.config import EnvConfig
from sb3_synagent.envs.coop_env import CoopManipulationEnv


def tiled(space: spaces.Box, n: int) -> spaces.Box:
    """``n`` copies of a flat Box side by side."""
    return spaces.Box(np.tile(space.low, n), np.tile(space.high, n), dtype=space.dtype)  # type: ignore[arg-type]


class JointControlEnv(gym.Env):
    """:class:`CoopManipulationEnv` (same keyword arguments as :class:`EnvConfig`) with its
    agents' observations and actions joined."""

    metadata = CoopManipulationEnv.metadata

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        self.scene = CoopManipulationEnv(
            EnvConfig.from_dict(kwargs, "JointControlEnv(...)"), render_mode=render_mode
        )
        self.render_mode = render_mode
        self.agents = list(self.scene.possible_agents)
        first = self.agents[0]
        self.observation_space = tiled(self.scene.observation_space(first), len(self.agents))
        self.action_space = tiled(self.scene.action_space(first), len(self.agents))
        self._a = self.scene.action_space(first).shape[0]

    def _join(self, obs: dict) -> np.ndarray:
        return np.concatenate([obs[a] for a in self.agents]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, infos = self.scene.reset(seed=seed, options=options)
        return self._join(obs), {"agents": [infos[a] for a in self.agents]}

    def step(self, action):
        act = np.asarray(action).reshape(len(self.agents), self._a)
        obs, rew, term, trunc, infos = self.scene.step(
            {a: act[i] for i, a in enumerate(self.agents)}
        )
        reward = float(np.mean([rew.get(a, 0.0) for a in self.agents]))
        terminated = any(bool(term.get(a, False)) for a in self.agents)
        truncated = any(bool(trunc.get(a, False)) for a in self.agents) and not terminated
        info = {"agents": [infos.get(a, {}) for a in self.agents]}
        return self._join(obs), reward, terminated, truncated, info

    def set_clips(self, names: list[str]) -> None:
        self.scene.set_clips(names)

    def render(self):
        return self.scene.render()

    def close(self) -> None:
        self.scene.close()
