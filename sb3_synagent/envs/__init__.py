"""Environments: the cooperative imitation ParallelEnv and its terms (no SB3 here). Importing
this registers the one-agent scene with Gymnasium (``gym.make("SynAgent/SoloImitation-v0",
dataset=...)``)."""

from sb3_synagent.envs.config import EnvConfig
from sb3_synagent.envs.coop_env import CoopManipulationEnv
from sb3_synagent.envs.registry import SCENES, make_scene, register_gym_ids, scene_config

register_gym_ids()

__all__ = ["SCENES", "CoopManipulationEnv", "EnvConfig", "make_scene", "scene_config"]
