"""Direct transfer, the baseline: the source's root pose and joint rotations copied onto the
agent's skeleton (what the paper shows failing: hands miss the object when bodies differ)."""

from __future__ import annotations

import numpy as np

from sb3_synagent.body.kinematics import Skeleton, angles_from_world, world_quats
from sb3_synagent.common.rotations import quat_to_matrix
from sb3_synagent.motion.clip import AgentMotion, Clip


def source_angles(agent: AgentMotion, names: tuple[str, ...]) -> np.ndarray:
    """Hinge angles ``(T, B-1, 3)`` of ``agent`` for the bodies ``names`` (root first): the
    recorded ones, or decomposed from the body rotations when there are none."""
    missing = [n for n in names if n not in agent.body_names]
    if missing:
        raise ValueError(
            f"the source has no body '{missing[0]}' (it has "
            f"{len(agent.body_names)} bodies; retarget with hands='none'?)"
        )
    sel = [agent.body_index(n) for n in names]
    if agent.joint_angles is not None:
        return agent.joint_angles[:, [i - 1 for i in sel[1:]]]
    skel = Skeleton.from_shape(None, "full" if len(names) == 52 else "none")
    return angles_from_world(skel, quat_to_matrix(agent.body_quat[:, sel]))


def direct_transfer(agent: AgentMotion, skeleton: Skeleton) -> AgentMotion:
    """``agent``'s motion on ``skeleton`` by copying its root pose and joint rotations."""
    names = skeleton.names
    angles = source_angles(agent, names)
    pos, rot = skeleton.forward_angles(agent.root_pos, agent.root_quat, angles)
    labels = agent.contact[:, [agent.body_index(n) for n in names]]
    return AgentMotion(
        names, pos, world_quats(rot), labels, angles, "synagent", skeleton.shape.copy()
    )


def direct_clip(clip: Clip, skeletons: list[Skeleton]) -> Clip:
    """Every person of ``clip`` transferred directly onto its skeleton."""
    agents = [direct_transfer(a, s) for a, s in zip(clip.agents, skeletons)]
    return clip.with_agents(agents, meta={**clip.meta, "retarget": "direct"})
