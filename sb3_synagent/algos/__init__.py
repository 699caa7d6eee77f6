"""Training algorithms: our on-policy base with rollout and loss hooks, MAPPO on it, and
DAgger-PPO (teachers distilled into a student, mixed with PPO) on MAPPO."""

from sb3_synagent.algos.base import HookedOnPolicy
from sb3_synagent.algos.dagger import DAggerPPO
from sb3_synagent.algos.mappo import MAPPO

__all__ = ["DAggerPPO", "HookedOnPolicy", "MAPPO"]
