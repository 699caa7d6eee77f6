"""Environments: the cooperative imitation ParallelEnv and its terms (no SB3 here)."""

from sb3_synagent.envs.config import EnvConfig
from sb3_synagent.envs.coop_env import CoopManipulationEnv

__all__ = ["CoopManipulationEnv", "EnvConfig"]
