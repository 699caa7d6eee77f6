"""Forward kinematics of the humanoid in numpy (the torch bridge body mirrors it).

A :class:`Skeleton` is the topology of a variant plus rest offsets for one shape. FK takes the
root pose and per-body local rotations (or hinge angles in the x-y-z convention) for ``T`` frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_synagent.body.shape import check_shape, offsets_for_shape
from sb3_synagent.body.skeleton import BODY_NAMES, HandsMode, body_names, parent_indices
from sb3_synagent.common.rotations import (
    euler_xyz_to_matrix,
    matrix_to_euler_xyz,
    matrix_to_quat,
    quat_to_matrix,
)


@dataclass(frozen=True)
class Skeleton:
    """Topology and rest offsets of one humanoid variant and shape.

    :param names: body names in data order (root first, parents before children)
    :param parents: ``(B,)`` parent index per body, -1 for the root
    :param offsets: ``(B, 3)`` rest offset of each body from its parent, metres, T-pose
    :param shape: ``(10,)`` the shape vector the offsets were made from
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    shape: np.ndarray

    @classmethod
    def from_shape(cls, beta: np.ndarray | None = None, hands: HandsMode = "full") -> Skeleton:
        """Our humanoid's skeleton for shape ``beta`` and hand variant ``hands``."""
        beta = check_shape(beta)
        names = body_names(hands)
        full = offsets_for_shape(beta)
        sel = [BODY_NAMES.index(n) for n in names]
        return cls(names, parent_indices(names), full[sel], beta)

    @property
    def n_bodies(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def tpose_positions(self) -> np.ndarray:
        """``(B, 3)`` joint positions in the T-pose with the root at the origin."""
        pos = np.zeros((self.n_bodies, 3))
        for i in range(1, self.n_bodies):
            pos[i] = pos[self.parents[i]] + self.offsets[i]
        return pos

    def forward(
        self, root_pos: np.ndarray, root_quat: np.ndarray, local_rot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """World positions and rotations of every body.

        :param root_pos: ``(T, 3)`` root (Pelvis) positions
        :param root_quat: ``(T, 4)`` root orientations, ``w x y z``
        :param local_rot: ``(T, B-1, 3, 3)`` rotation of each non-root body in its parent's frame
        :return: positions ``(T, B, 3)`` and rotation matrices ``(T, B, 3, 3)``
        """
        root_pos = np.asarray(root_pos, dtype=np.float64)
        n_frames = root_pos.shape[0]
        pos = np.empty((n_frames, self.n_bodies, 3))
        rot = np.empty((n_frames, self.n_bodies, 3, 3))
        pos[:, 0] = root_pos
        rot[:, 0] = quat_to_matrix(root_quat)
        for i in range(1, self.n_bodies):
            p = self.parents[i]
            pos[:, i] = pos[:, p] + rot[:, p] @ self.offsets[i]
            rot[:, i] = rot[:, p] @ local_rot[:, i - 1]
        return pos, rot

    def forward_angles(
        self, root_pos: np.ndarray, root_quat: np.ndarray, angles: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """FK from hinge angles ``(T, B-1, 3)`` (x, y, z per body) instead of rotations."""
        return self.forward(root_pos, root_quat, euler_xyz_to_matrix(angles))

    def local_from_world(self, world_rot: np.ndarray) -> np.ndarray:
        """``(T, B-1, 3, 3)`` local rotations from world rotations ``(T, B, 3, 3)``."""
        par = world_rot[:, self.parents[1:]]
        return np.swapaxes(par, -1, -2) @ world_rot[:, 1:]


def angles_from_world(skeleton: Skeleton, world_rot: np.ndarray) -> np.ndarray:
    """Hinge angles ``(T, B-1, 3)`` in the x-y-z convention from world rotations."""
    return matrix_to_euler_xyz(skeleton.local_from_world(world_rot))


def world_quats(world_rot: np.ndarray) -> np.ndarray:
    """``(..., 4)`` quaternions ``w x y z`` of rotation matrices ``(..., 3, 3)``."""
    return matrix_to_quat(world_rot)
