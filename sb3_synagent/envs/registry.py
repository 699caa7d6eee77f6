"""Named scenes: the environment ids of the training stages and their defaults.

| id | agents | what |
|---|---|---|
| ``SynAgent/SoloImitation-v0`` | 1 | Stage I solo imitation (also a Gymnasium id: ``gym.make``) |
| ``SynAgent/DuoImitation-v0`` | 2 | Stage I: one-person clips duplicated, collisions off |
| ``SynAgent/PairImitation-v0`` | 2 | Stage II: two-person clips, collisions on |
| ``SynAgent/PairImitationCentral-v0`` | 2 | the same, both agents one Gym agent (centralised) |
| ``SynAgent/PairTrajectory-v0`` | 2 | Stage III: object-trajectory task, collisions on |
| ``SynAgent/SoloGoal-v0`` | 1 | the CooHOI-style baseline alone: carry to a final target |
| ``SynAgent/PairGoal-v0`` | 2 | the CooHOI-style baseline, two agents, collisions on |

The dataset and the humanoid variant (``dataset=...``, ``hands=...``) and any other
:class:`~sb3_synagent.envs.config.EnvConfig` field come as keyword arguments (zoo
``env_kwargs``). The multi-agent ids are made into SB3 ``VecEnv`` s by
``sb3_synagent.wrappers.make_selfplay_env``; the one-agent id and the centralised one are
Gymnasium ``Env`` s (:data:`GYM_IDS`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from sb3_synagent.envs.config import EnvConfig
from sb3_synagent.envs.coop_env import CoopManipulationEnv

SCENES: dict[str, dict[str, Any]] = {
    "SynAgent/SoloImitation-v0": {"n_agents": 1, "task": "imitation", "agent_collisions": False},
    "SynAgent/DuoImitation-v0": {
        "n_agents": 2,
        "task": "imitation",
        "duplicate": True,
        "agent_collisions": False,
    },
    "SynAgent/PairImitation-v0": {
        "n_agents": 2,
        "task": "imitation",
        "duplicate": False,
        "agent_collisions": True,
    },
    "SynAgent/PairImitationCentral-v0": {
        "n_agents": 2,
        "task": "imitation",
        "duplicate": False,
        "agent_collisions": True,
    },
    "SynAgent/PairTrajectory-v0": {
        "n_agents": 2,
        "task": "trajectory",
        "duplicate": False,
        "agent_collisions": True,
    },
    "SynAgent/SoloGoal-v0": {"n_agents": 1, "task": "goal", "agent_collisions": False},
    "SynAgent/PairGoal-v0": {
        "n_agents": 2,
        "task": "goal",
        "duplicate": False,
        "agent_collisions": True,
    },
}
#: Gymnasium ids -> their entry point (one policy action drives all of the scene's agents)
GYM_ENTRY_POINTS = {
    "SynAgent/SoloImitation-v0": "sb3_synagent.envs.single:SingleAgentEnv",
    "SynAgent/SoloGoal-v0": "sb3_synagent.envs.single:SingleAgentEnv",
    "SynAgent/PairImitationCentral-v0": "sb3_synagent.envs.joint:JointControlEnv",
}
GYM_IDS = tuple(GYM_ENTRY_POINTS)


def scene_config(env_id: str, **env_kwargs: Any) -> EnvConfig:
    """The config of scene ``env_id`` with ``env_kwargs`` over its defaults."""
    if env_id not in SCENES:
        raise KeyError(f"unknown environment id '{env_id}'; known: {', '.join(SCENES)}")
    fixed = {k: v for k, v in env_kwargs.items() if k == "n_agents" and v != SCENES[env_id][k]}
    if fixed:
        raise ValueError(
            f"{env_id} has {SCENES[env_id]['n_agents']} agent(s); pick another id "
            "instead of env_kwargs n_agents"
        )
    return EnvConfig.from_dict({**SCENES[env_id], **env_kwargs}, f"env_kwargs of {env_id}")


def make_scene(
    env_id: str, render_mode: str | None = None, **env_kwargs: Any
) -> CoopManipulationEnv:
    """One PettingZoo scene of ``env_id``."""
    return CoopManipulationEnv(scene_config(env_id, **env_kwargs), render_mode=render_mode)


def register_gym_ids() -> None:
    """Register the Gymnasium scenes (idempotent)."""
    for env_id, entry in GYM_ENTRY_POINTS.items():
        if env_id not in gym.registry:
            defaults = dict(SCENES[env_id])
            if entry.endswith("SingleAgentEnv"):
                defaults.pop("n_agents")  # always one
            gym.register(env_id, entry_point=entry, kwargs=defaults)
