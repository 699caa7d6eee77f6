"""What acts in an evaluation: a trained policy
(:class:`~sb3_synagent.policies.frozen.PolicyActor`, the one class of a trained policy acting,
teachers included; a solo policy on each agent is the InterMimic-style baseline), open-loop
PD tracking, or the zero action.

An actor maps a scene and its per-agent observations ``{agent: (D,)}`` to actions ``{agent:
(A,)}``.
"""

from __future__ import annotations

import numpy as np

from sb3_synagent.envs.coop_env import CoopManipulationEnv
from sb3_synagent.policies.frozen import PolicyActor

__all__ = ["PolicyActor", "ReferencePD", "ZeroAction"]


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
