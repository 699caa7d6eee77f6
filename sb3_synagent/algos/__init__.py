"""Training algorithms: our on-policy base with loss hooks, and MAPPO on it."""

from sb3_synagent.algos.base import HookedOnPolicy
from sb3_synagent.algos.mappo import MAPPO

__all__ = ["HookedOnPolicy", "MAPPO"]
