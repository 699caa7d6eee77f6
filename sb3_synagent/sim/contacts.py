"""Contact forces between each agent body and the object, from MuJoCo's contact list."""

from __future__ import annotations

import mujoco
import numpy as np
from numba import njit

from sb3_synagent.sim.scene import Scene


@njit(cache=True, nogil=True)
def _object_normal_forces(
    geom1,
    geom2,
    efc_address,
    dim,
    efc_force,
    is_object_geom,
    geom_agent,
    geom_agent_body,
    n,
    b,
    pyramidal,
):
    out = np.zeros((n, b))
    for k in range(geom1.shape[0]):
        g1, g2 = geom1[k], geom2[k]
        if is_object_geom[g1]:
            other = g2
        elif is_object_geom[g2]:
            other = g1
        else:
            continue
        agent = geom_agent[other]
        adr = efc_address[k]
        if agent < 0 or adr < 0:
            continue
        if pyramidal:  # the normal force is the sum of the pyramid's edge forces
            f = 0.0
            for e in range(2 * (dim[k] - 1)):
                f += efc_force[adr + e]
        else:
            f = efc_force[adr]
        out[agent, geom_agent_body[other]] += abs(f)
    return out


def object_contact_forces(scene: Scene) -> np.ndarray:
    """``(N, B)`` normal force (newtons) the object exerts on each agent body."""
    m, d = scene.model, scene.data
    ncon = d.ncon
    con = d.contact
    pyramidal = m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    return _object_normal_forces(
        con.geom1[:ncon],
        con.geom2[:ncon],
        con.efc_address[:ncon],
        con.dim[:ncon],
        d.efc_force,
        scene.is_object_geom,
        scene.geom_agent,
        scene.geom_agent_body,
        scene.n_agents,
        len(scene.agents[0].body_ids),
        pyramidal,
    )
