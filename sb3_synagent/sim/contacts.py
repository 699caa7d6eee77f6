"""Contact forces between each agent body and the object (and the floor), from MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np

from sb3_synagent.sim.scene import Scene

_force6 = np.zeros(6)


def agent_contact_forces(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Normal contact force magnitudes per agent body.

    :return: ``(N, B)`` force from the object on each body, and ``(N, B)`` force from anything
        (object, floor, other agents)
    """
    m, d = scene.model, scene.data
    n, b = scene.n_agents, len(scene.agents[0].body_ids)
    with_object = np.zeros((n, b))
    total = np.zeros((n, b))
    ncon = d.ncon
    if ncon == 0:
        return with_object, total
    g1 = d.contact.geom1[:ncon]
    g2 = d.contact.geom2[:ncon]
    a1, a2 = scene.geom_agent[g1], scene.geom_agent[g2]
    for k in np.flatnonzero((a1 >= 0) | (a2 >= 0)):
        mujoco.mj_contactForce(m, d, int(k), _force6)
        f = abs(_force6[0])
        obj = scene.is_object_geom[g1[k]] or scene.is_object_geom[g2[k]]
        for agent, geom in ((a1[k], g1[k]), (a2[k], g2[k])):
            if agent >= 0:
                body = scene.geom_agent_body[geom]
                total[agent, body] += f
                if obj:
                    with_object[agent, body] += f
    return with_object, total
