"""Forward kinematics of the humanoid in numpy (the torch bridge body mirrors it).

A :class:`Skeleton` is the topology of a variant plus rest offsets for one shape. FK takes the
root pose and per-body local rotations (or hinge angles in the x-y-z convention) for ``T`` frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_synagent.body.shape import check_shape, offsets_for_shape
from sb3_synagent.body.skeleton import (
    BODY_NAMES,
    HandsMode,
    body_names,
    joint_range_deg,
    parent_indices,
)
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


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def hinge_angles(local_rot: np.ndarray, body_names: tuple[str, ...]) -> np.ndarray:
    """Hinge angles ``(T, J, 3)`` (x, y, z) of local rotations ``(T, J, 3, 3)``.

    Every rotation has two x-y-z decompositions, ``(a, b, c)`` and ``(a + pi, pi - b, c + pi)``;
    a knee bent past 90 degrees is ``(0, 100, 0)`` in one and ``(180, 80, 180)`` in the other.
    For each joint the one inside (or least outside) the joint's ranges wins.

    :param body_names: the ``J`` (non-root) bodies the rotations belong to
    """
    first = matrix_to_euler_xyz(local_rot)
    second = _wrap(first + np.array([np.pi, 0.0, np.pi]))
    second[..., 1] = _wrap(np.pi - first[..., 1])
    ranges = np.deg2rad(np.stack([joint_range_deg(n) for n in body_names]))  # (J, 3, 2)

    def outside(sol: np.ndarray) -> np.ndarray:
        excess = np.maximum(ranges[..., 0] - sol, 0) + np.maximum(sol - ranges[..., 1], 0)
        return excess.sum(-1) + 1e-3 * (np.abs(sol[..., 0]) + np.abs(sol[..., 2]))

    if first.ndim < 3:
        return np.where((outside(second) < outside(first))[..., None], second, first)
    # over time, switching decompositions costs CONTINUITY per radian of jump, so a joint
    # outside its range in both keeps the one it had instead of flipping back and forth
    cost1, cost2 = outside(first), outside(second)
    angles = np.empty_like(first)
    prev = np.where((cost2 < cost1)[0, :, None], second[0], first[0])
    angles[0] = prev
    for t in range(1, len(first)):
        c1 = cost1[t] + _CONTINUITY * np.abs(_wrap(first[t] - prev)).sum(-1)
        c2 = cost2[t] + _CONTINUITY * np.abs(_wrap(second[t] - prev)).sum(-1)
        prev = np.where((c2 < c1)[:, None], second[t], first[t])
        angles[t] = prev
    return _continuous_near_lock(local_rot, angles)


_CONTINUITY = 0.3
_LOCK_COS = 0.35  # |cos(y)| below this: x and z start to trade off (gimbal lock at y = 90 deg)
_LOCK_DAMPING = 0.03
_LOCK_TOLERANCE = np.deg2rad(3.0)


def _continuous_near_lock(local_rot: np.ndarray, angles: np.ndarray, iters: int = 10) -> np.ndarray:
    """Near gimbal lock (y near +-90 deg, e.g. the hips in a deep squat) the exact x and z
    angles swing by up to 180 degrees within a few frames, which no PD loop can follow. There
    the angles are re-solved by damped least squares from the previous frame's: they move
    continuously and reproduce the rotation to within 3 degrees (exact again away from the
    lock). Positions and rotations of a clip are stored exactly; only its hinge angles are
    this smoothed representation."""
    out = angles.copy()
    near = np.abs(np.cos(angles[..., 1])) < _LOCK_COS
    eye = np.eye(3)
    for t in range(1, len(out)):
        j = np.flatnonzero(near[t])
        if j.size == 0:
            continue
        target = local_rot[t, j]
        prev = out[t - 1, j]
        theta = prev.copy()
        for _ in range(iters):
            base = euler_xyz_to_matrix(theta)
            r = (base - target).reshape(len(j), 9)
            jac = np.stack(
                [
                    (euler_xyz_to_matrix(theta + 1e-6 * eye[k]) - base).reshape(len(j), 9) / 1e-6
                    for k in range(3)
                ],
                axis=-1,
            )
            h = np.swapaxes(jac, 1, 2) @ jac + _LOCK_DAMPING * eye
            g = np.einsum("jnk,jn->jk", jac, r) + _LOCK_DAMPING * (theta - prev)
            theta = theta - np.linalg.solve(h, g[..., None])[..., 0]
        rel = np.swapaxes(euler_xyz_to_matrix(theta), -1, -2) @ target
        err = np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1))
        ok = err < _LOCK_TOLERANCE
        out[t, j[ok]] = _wrap(theta[ok])
    return out


def angles_from_world(skeleton: Skeleton, world_rot: np.ndarray) -> np.ndarray:
    """Hinge angles ``(T, B-1, 3)`` of our convention from world rotations ``(T, B, 3, 3)``."""
    return hinge_angles(skeleton.local_from_world(world_rot), skeleton.names[1:])


def world_quats(world_rot: np.ndarray) -> np.ndarray:
    """``(..., 4)`` quaternions ``w x y z`` of rotation matrices ``(..., 3, 3)``."""
    return matrix_to_quat(world_rot)
