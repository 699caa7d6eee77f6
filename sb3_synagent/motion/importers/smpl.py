"""SMPL/SMPL-X conventions for importers: joint tree, canonical frame, up axis, hands.

SMPL's canonical body frame is x = body left, y = up, z = forward; ours is x forward, y left,
z up. A body's world rotation in our convention is ``R_smpl @ C`` with ``C`` below, and a local
rotation is ``C.T @ R_local_smpl @ C``.
"""

from __future__ import annotations

import numpy as np

from sb3_synagent.body.kinematics import hinge_angles
from sb3_synagent.body.shape import template_offsets
from sb3_synagent.body.skeleton import BODY_NAMES, FINGER_BODIES, parent_indices
from sb3_synagent.common.rotations import matrix_to_quat, rot_x

#: SMPL/SMPL-X body joints 0-21 in their file order, with our names.
SMPL_BODY_JOINTS: tuple[str, ...] = (
    "Pelvis",
    "L_Hip",
    "R_Hip",
    "Torso",
    "L_Knee",
    "R_Knee",
    "Spine",
    "L_Ankle",
    "R_Ankle",
    "Chest",
    "L_Toe",
    "R_Toe",
    "Neck",
    "L_Thorax",
    "R_Thorax",
    "Head",
    "L_Shoulder",
    "R_Shoulder",
    "L_Elbow",
    "R_Elbow",
    "L_Wrist",
    "R_Wrist",
)
SMPL_PARENTS = np.array([-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19])
#: SMPL-X joints 25-39 / 40-54: the 15 finger joints per hand, same order as ours.
SMPLX_LEFT_HAND = slice(25, 40)
SMPLX_RIGHT_HAND = slice(40, 55)

#: Columns are our canonical axes expressed in SMPL's canonical frame.
CANONICAL_TO_SMPL = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
UP_AXES = ("y", "z")


def world_to_z_up(up_axis: str) -> np.ndarray:
    """Rotation taking a source world with ``up_axis`` up to our z-up world."""
    if up_axis == "z":
        return np.eye(3)
    if up_axis == "y":
        return rot_x(np.pi / 2)
    raise ValueError(f"up axis must be one of {UP_AXES}, got {up_axis!r}")


def smpl_global_rotations(local: np.ndarray) -> np.ndarray:
    """``(T, 22, 3, 3)`` world rotations (SMPL canonical) from local ones (root first)."""
    out = np.empty_like(local)
    out[:, 0] = local[:, 0]
    for i in range(1, len(SMPL_PARENTS)):
        out[:, i] = out[:, SMPL_PARENTS[i]] @ local[:, i]
    return out


def smpl_fk(root_pos: np.ndarray, world_rot: np.ndarray, rest_offsets: np.ndarray) -> np.ndarray:
    """``(T, 22, 3)`` joint positions from world rotations and rest offsets (SMPL frame)."""
    pos = np.empty(world_rot.shape[:2] + (3,))
    pos[:, 0] = root_pos
    for i in range(1, len(SMPL_PARENTS)):
        p = SMPL_PARENTS[i]
        pos[:, i] = pos[:, p] + world_rot[:, p] @ rest_offsets[i]
    return pos


def to_our_bodies(
    pos22: np.ndarray, rot22_smpl: np.ndarray, world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Re-order SMPL joints into our 52-body layout and convert frames.

    :return: positions ``(T, 52, 3)`` (fingers NaN until :func:`pose_fingers`) and world
        rotations ``(T, 52, 3, 3)`` in our body convention (fingers copy their wrist)
    """
    t = pos22.shape[0]
    pos = np.full((t, len(BODY_NAMES), 3), np.nan)
    rot = np.empty((t, len(BODY_NAMES), 3, 3))
    ours = world @ rot22_smpl @ CANONICAL_TO_SMPL
    for j, name in enumerate(SMPL_BODY_JOINTS):
        k = BODY_NAMES.index(name)
        pos[:, k] = pos22[:, j] @ world.T
        rot[:, k] = ours[:, j]
    for name in FINGER_BODIES:
        rot[:, BODY_NAMES.index(name)] = rot[:, BODY_NAMES.index(name[:2] + "Wrist")]
    return pos, rot


def pose_fingers(pos: np.ndarray, rot: np.ndarray, known: np.ndarray | None = None) -> np.ndarray:
    """Fill finger positions by FK of our template hand from the recorded wrist pose.

    :param known: ``(52,)`` bool, bodies whose positions are trusted (others are recomputed)
    """
    pos = pos.copy()
    offsets = template_offsets()
    parents = parent_indices(BODY_NAMES)
    for i, name in enumerate(BODY_NAMES):
        if name in FINGER_BODIES and (known is None or not known[i]):
            p = parents[i]
            pos[:, i] = pos[:, p] + rot[:, p] @ offsets[i]
    return pos


def local_angles(rot: np.ndarray) -> np.ndarray:
    """``(T, 51, 3)`` hinge angles of our convention from world rotations ``(T, 52, 3, 3)``."""
    parents = parent_indices(BODY_NAMES)
    local = np.swapaxes(rot[:, parents[1:]], -1, -2) @ rot[:, 1:]
    return hinge_angles(local, BODY_NAMES[1:])


def quats(rot: np.ndarray) -> np.ndarray:
    return matrix_to_quat(rot)
