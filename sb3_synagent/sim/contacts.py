"""Contact forces between each agent body and the object, from MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np

from sb3_synagent.sim.scene import Scene

_force6 = np.zeros(6)


def object_contact_forces(scene: Scene) -> np.ndarray:
    """``(N, B)`` normal force (newtons) the object exerts on each agent body."""
    m, d = scene.model, scene.data
    n, b = scene.n_agents, len(scene.agents[0].body_ids)
    out = np.zeros((n, b))
    ncon = d.ncon
    if ncon == 0:
        return out
    g1 = d.contact.geom1[:ncon]
    g2 = d.contact.geom2[:ncon]
    obj1, obj2 = scene.is_object_geom[g1], scene.is_object_geom[g2]
    other = np.where(obj1, g2, g1)
    agent = scene.geom_agent[other]
    for k in np.flatnonzero((obj1 | obj2) & (agent >= 0)):
        mujoco.mj_contactForce(m, d, int(k), _force6)
        out[agent[k], scene.geom_agent_body[other[k]]] += abs(_force6[0])
    return out
