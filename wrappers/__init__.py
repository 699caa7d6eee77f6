"""``sb3_synagent.wrappers``: the bridge from the PettingZoo environments to SB3:
:class:`SelfPlayVecEnv`, K scenes x N agents as K*N slots of one shared policy.

This folder sits at the top level of the repository, as the design card asks, and installs as
``sb3_synagent.wrappers`` through ``package_dir`` in ``setup.cfg``; never import it as a
top-level ``wrappers`` package.
"""

from sb3_synagent.wrappers.factory import make_selfplay_env
from sb3_synagent.wrappers.selfplay import SelfPlayVecEnv
from sb3_synagent.wrappers.sharded import ShardedVecEnv

__all__ = ["SelfPlayVecEnv", "ShardedVecEnv", "make_selfplay_env"]
