"""Read the simulated state of every agent and the object out of MuJoCo's arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_synagent.envs.terms.kernels import gather_bodies
from sb3_synagent.sim.scene import Scene


@dataclass
class SimState:
    """World-frame state, ``N`` agents, ``B`` bodies, ``J`` hinges each."""

    body_pos: np.ndarray  # (N, B, 3)
    body_quat: np.ndarray  # (N, B, 4)
    body_linvel: np.ndarray  # (N, B, 3)
    body_angvel: np.ndarray  # (N, B, 3)
    joint_vel: np.ndarray  # (N, J)
    object_pos: np.ndarray  # (3,)
    object_quat: np.ndarray  # (4,)
    object_linvel: np.ndarray  # (3,)
    object_angvel: np.ndarray  # (3,)
    object_mat: np.ndarray  # (3, 3) rotation matrix of the object
    body_mat: np.ndarray  # (N, B, 3, 3) rotation matrices of the bodies


class StateReader:
    """Index arrays prepared once per scene, so each read is a few vectorised gathers."""

    def __init__(self, scene: Scene):
        self.scene = scene
        m = scene.model
        self.body_ids = np.stack([a.body_ids for a in scene.agents])  # (N, B)
        self.root_of = m.body_rootid[self.body_ids]
        self.hinge_vel = np.stack([np.arange(a.qvel.start + 6, a.qvel.stop) for a in scene.agents])

    def read(self) -> SimState:
        d = self.scene.data
        pos, quat, mat, lin, ang = gather_bodies(
            self.body_ids, self.root_of, d.xpos, d.xquat, d.xmat, d.cvel, d.subtree_com
        )
        oq = d.qpos[self.scene.object_qpos]
        ov = d.qvel[self.scene.object_qvel]
        omat = d.xmat[self.scene.object_body].reshape(3, 3).copy()
        return SimState(
            pos,
            quat,
            lin,
            ang,
            d.qvel[self.hinge_vel],
            oq[:3].copy(),
            oq[3:].copy(),
            ov[:3].copy(),
            omat @ ov[3:],
            omat,
            mat,
        )
