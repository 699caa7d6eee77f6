"""A one-agent scene as a Gymnasium ``Env``, for plain SB3 algorithms (solo imitation)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from sb3_synagent.envs.config import EnvConfig
from sb3_synagent.envs.coop_env import CoopManipulationEnv


class SingleAgentEnv(gym.Env):
    """:class:`CoopManipulationEnv` with one agent, its dicts unwrapped (same keyword
    arguments as :class:`EnvConfig`)."""

    metadata = CoopManipulationEnv.metadata

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        config = EnvConfig.from_dict({**kwargs, "n_agents": 1}, "SingleAgentEnv(...)")
        self.scene = CoopManipulationEnv(config, render_mode=render_mode)
        self.render_mode = render_mode
        self.observation_space = self.scene.observation_space("agent_0")
        self.action_space = self.scene.action_space("agent_0")

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, infos = self.scene.reset(seed=seed, options=options)
        return obs["agent_0"], infos["agent_0"]

    def step(self, action):
        obs, rew, term, trunc, infos = self.scene.step({"agent_0": action})
        return (obs["agent_0"], rew["agent_0"], term["agent_0"], trunc["agent_0"], infos["agent_0"])

    def set_clips(self, names: list[str]) -> None:
        self.scene.set_clips(names)

    def action_radians(self):
        """Radians of PD target per unit of action, per dimension (see
        :meth:`CoopManipulationEnv.action_radians`)."""
        return self.scene.action_radians()[0]

    def action_convention(self):
        """How the actions map to PD targets (see
        :meth:`CoopManipulationEnv.action_convention`)."""
        return self.scene.action_convention()

    def reference_action(self):
        """The action of open-loop PD tracking of the reference at this step (see
        :meth:`CoopManipulationEnv.reference_action`)."""
        return self.scene.reference_action()[0]

    def render(self):
        return self.scene.render()

    def close(self) -> None:
        self.scene.close()
