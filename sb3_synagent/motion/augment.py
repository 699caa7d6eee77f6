"""Stage I augmentation: a single person duplicated into a second agent.

The duplicate stands exactly where the original does, or at a random nearby offset on the
ground plane (the object stays where it is, so the duplicate's contacts are with the same
object only when it stands on the original).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sb3_synagent.motion.clip import AgentMotion, Clip
from sb3_synagent.motion.contacts import labels_from_distance, surface_distances


def duplicate_agent(
    clip: Clip,
    offset: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
    max_offset: float = 0.0,
    surface_points: np.ndarray | None = None,
) -> Clip:
    """A two-agent clip from a one-agent clip.

    :param offset: ``(2,)`` ground-plane shift of the duplicate (wins over ``max_offset``)
    :param max_offset: when > 0 and no ``offset`` is given, the duplicate is shifted by a
        random vector of length up to this (metres), drawn from ``rng``
    :param surface_points: the object's surface points; with them a displaced twin's contact
        labels are recomputed from its distances, without them its +1 labels become 0
    """
    if clip.n_agents != 1:
        raise ValueError(f"clip '{clip.name}' has {clip.n_agents} agents; duplication needs 1")
    if offset is None:
        offset = np.zeros(2)
        if max_offset > 0:
            rng = rng or np.random.default_rng()
            ang = rng.uniform(-np.pi, np.pi)
            offset = rng.uniform(0.0, max_offset) * np.array([np.cos(ang), np.sin(ang)])
    offset = np.asarray(offset, dtype=np.float64).reshape(2)
    a = clip.agents[0]
    shift = np.array([offset[0], offset[1], 0.0])
    twin = replace(
        a,
        body_pos=a.body_pos + shift,
        body_quat=a.body_quat.copy(),
        contact=a.contact.copy(),
        joint_angles=None if a.joint_angles is None else a.joint_angles.copy(),
    )
    if np.any(offset != 0):
        # the original's labels no longer describe a displaced twin's distance to the object
        if surface_points is not None:
            dist = surface_distances(
                twin.body_pos, clip.object_pos, clip.object_quat, surface_points
            )
            labels = labels_from_distance(dist)
        else:
            labels = np.where(twin.contact == 1, 0, twin.contact).astype(np.int8)
        twin = replace(twin, contact=labels)
    meta = dict(clip.meta, augmented={"duplicate_offset": offset.tolist()})
    agents: list[AgentMotion] = [a, twin]
    return clip.with_agents(agents, name=f"{clip.name}_dup", meta=meta)
