"""Joint positions of our humanoid and their analytic derivatives, one frame at a time.

Variables per person: root position (3), a root rotation increment (3, a world-frame rotation
vector applied on the left: ``R <- exp(d) R``) and the hinge angles (``3 (B - 1)``, x then y then
z per body). The derivative of body ``k``'s position along a hinge of body ``j`` is
``axis_j x (p_k - p_j)`` when ``k`` is ``j`` or below it, else zero. The torch bridge body checks
these against automatic differentiation in the tests.
"""

from __future__ import annotations

import numpy as np

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.common.rotations import rot_x, rot_y, rot_z


class FrameKinematics:
    """FK and ``d positions / d variables`` for one skeleton."""

    def __init__(self, skeleton: Skeleton):
        self.skeleton = skeleton
        b = skeleton.n_bodies
        self.n_bodies = b
        self.n_vars = 6 + 3 * (b - 1)
        below = np.eye(b, dtype=bool)  # below[k, j]: k is j or a descendant of j
        for k in range(b):
            j = skeleton.parents[k]
            while j >= 0:
                below[k, j] = True
                j = skeleton.parents[j]
        self.below = below[:, 1:]  # (B, B-1): hinged bodies only

    def positions(
        self, root_pos: np.ndarray, root_rot: np.ndarray, angles: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(B, 3)`` and the world axes ``(B-1, 3, 3)`` of every hinge (row a: the
        axis of hinge a of that body)."""
        sk = self.skeleton
        pos = np.empty((self.n_bodies, 3))
        rot = np.empty((self.n_bodies, 3, 3))
        axes = np.empty((self.n_bodies - 1, 3, 3))
        pos[0], rot[0] = root_pos, root_rot
        rx, ry, rz = rot_x(angles[:, 0]), rot_y(angles[:, 1]), rot_z(angles[:, 2])
        for i in range(1, self.n_bodies):
            p = sk.parents[i]
            rp = rot[p]
            a = rp @ rx[i - 1]
            b = a @ ry[i - 1]
            axes[i - 1, 0], axes[i - 1, 1], axes[i - 1, 2] = rp[:, 0], a[:, 1], b[:, 2]
            pos[i] = pos[p] + rp @ sk.offsets[i]
            rot[i] = b @ rz[i - 1]
        return pos, axes

    def jacobian(self, pos: np.ndarray, axes: np.ndarray) -> np.ndarray:
        """``(B, 3, V)``: derivative of every body position along every variable."""
        b = self.n_bodies
        jac = np.zeros((b, 3, self.n_vars))
        jac[:, :, :3] = np.eye(3)
        rel = pos - pos[0]
        jac[:, :, 3:6] = np.cross(np.eye(3)[None], rel[:, None, :]).transpose(0, 2, 1)
        diff = pos[:, None, :] - pos[None, 1:, :]  # (B, B-1, 3): p_k - p_j
        hinge = np.cross(axes[None], diff[:, :, None, :])  # (B, B-1, 3 hinges, 3)
        hinge *= self.below[:, :, None, None]
        jac[:, :, 6:] = hinge.reshape(b, -1, 3).transpose(0, 2, 1)
        return jac
