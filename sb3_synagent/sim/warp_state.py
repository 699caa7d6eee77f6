"""The simulated state of K worlds read out of MuJoCo Warp's arrays as batched torch tensors.

:class:`BatchedStateReader` is :class:`~sb3_synagent.envs.sim_state.StateReader` for
:class:`~sb3_synagent.sim.warp_batch.WarpWorlds`: the same quantities (world frame, agents
in the scene's order, bodies in the skeleton's), each with a leading world axis, gathered by
index tensors on the Warp device (no host copy). Body rotation matrices come from the body
quaternions (MuJoCo Warp keeps no ``xmat``); linear velocities of the body origins from
``cvel`` (taken at the tree's subtree centre of mass) as the CPU reader does.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from sb3_synagent.sim.warp_batch import WarpWorlds


@dataclass
class BatchedState:
    """:class:`~sb3_synagent.envs.sim_state.SimState` with a leading ``K`` (torch)."""

    body_pos: object  # (K, N, B, 3)
    body_quat: object  # (K, N, B, 4) w x y z
    body_linvel: object  # (K, N, B, 3)
    body_angvel: object  # (K, N, B, 3)
    joint_vel: object  # (K, N, J)
    object_pos: object  # (K, 3)
    object_quat: object  # (K, 4)
    object_linvel: object  # (K, 3)
    object_angvel: object  # (K, 3) world frame
    object_mat: object  # (K, 3, 3)
    body_mat: object  # (K, N, B, 3, 3)

    def world(self, k: int) -> dict[str, np.ndarray]:
        """World ``k``'s arrays as numpy (float64), named as SimState's fields."""
        return {f.name: getattr(self, f.name)[k].double().cpu().numpy() for f in fields(self)}


def quat_to_mat(q):
    """``(..., 4)`` unit quaternions ``w x y z`` -> ``(..., 3, 3)`` rotation matrices."""
    import torch as th

    w, x, y, z = q.unbind(-1)
    rows = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )
    return th.stack([th.stack(r, -1) for r in rows], -2)


class BatchedStateReader:
    """Index tensors made once per batch; each :meth:`read` is a few gathers."""

    def __init__(self, worlds: WarpWorlds):
        import torch as th

        self.worlds = worlds
        scene, m = worlds.scene, worlds.scene.model
        dev = worlds.tensor("qpos").device
        ids = np.stack([a.body_ids for a in scene.agents])
        as_long = lambda a: th.as_tensor(np.asarray(a), dtype=th.long, device=dev)  # noqa: E731
        self.body_ids = as_long(ids)
        self.root_of = as_long(m.body_rootid[ids])
        hinge = [np.arange(a.qvel.start + 6, a.qvel.stop) for a in scene.agents]
        self.hinge_vel = as_long(np.stack(hinge))
        self.object_qpos = as_long(np.arange(m.nq)[scene.object_qpos])
        self.object_qvel = as_long(np.arange(m.nv)[scene.object_qvel])
        self.object_body = int(scene.object_body)

    def read(self) -> BatchedState:
        import torch as th

        w = self.worlds
        xpos, xquat = w.tensor("xpos"), w.tensor("xquat")
        cvel, com = w.tensor("cvel"), w.tensor("subtree_com")
        qpos, qvel = w.tensor("qpos"), w.tensor("qvel")
        pos, quat = xpos[:, self.body_ids], xquat[:, self.body_ids]
        ang, lin0 = cvel[:, self.body_ids, :3], cvel[:, self.body_ids, 3:]
        r = pos - com[:, self.root_of]
        lin = lin0 + th.linalg.cross(ang, r)  # v_origin = v_com + w x (origin - com)
        oq, ov = qpos[:, self.object_qpos], qvel[:, self.object_qvel]
        omat = quat_to_mat(xquat[:, self.object_body])
        return BatchedState(
            pos,
            quat,
            lin,
            ang,
            qvel[:, self.hinge_vel],
            oq[:, :3],
            oq[:, 3:],
            ov[:, :3],
            (omat @ ov[:, 3:, None])[..., 0],
            omat,
            quat_to_mat(quat),
        )
