"""CORE4D real two-person sequences: one folder per sequence.

``person1_poses.npz`` / ``person2_poses.npz`` hold a pickled dict under ``arr_0`` (so opening
them needs the explicit pickle opt-in) with ``betas`` (N, 10), ``global_orient`` (N, 3),
``transl`` (N, 3), ``body_pose`` (N, 21, 3) or (N, 63), ``joints`` (N, 127, 3) SMPL-X joints;
the object's world transforms are (N, 4, 4) in ``object_poses.npy`` (name configurable).
CORE4D documents neither its frame rate nor its up axis, so both are required arguments: we
never guess them.

Body positions are the SMPL-X joints (fingers included, joints 25-54); rotations come from
``global_orient`` and ``body_pose`` through the SMPL tree; finger rotations copy the wrist (the
hand pose is PCA-coded and needs the SMPL-X model to decode).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sb3_synagent.body.skeleton import BODY_NAMES, FINGER_BODIES
from sb3_synagent.common.rotations import axis_angle_to_matrix, matrix_to_quat
from sb3_synagent.motion.clip import AgentMotion, Clip, MotionFormatError, check_fps
from sb3_synagent.motion.contacts import labels_from_distance, surface_distances
from sb3_synagent.motion.importers.base import field_array, require_pickle_opt_in
from sb3_synagent.motion.importers.smpl import (
    SMPLX_LEFT_HAND,
    SMPLX_RIGHT_HAND,
    UP_AXES,
    local_angles,
    smpl_global_rotations,
    to_our_bodies,
    world_to_z_up,
)

PERSON_FILES = ("person1_poses.npz", "person2_poses.npz")


def _load_person(path: Path, allow_pickle: bool) -> dict[str, Any]:
    if not path.exists():
        raise MotionFormatError(path.parent, path.name, "missing file")
    require_pickle_opt_in(path, allow_pickle, "CORE4D person pose (.npz with a pickled dict)")
    try:
        with np.load(path, allow_pickle=True) as z:
            data = z["arr_0"].item()
    except Exception as exc:
        raise MotionFormatError(path, "arr_0", f"not a readable pose dict ({exc})") from exc
    if not isinstance(data, dict):
        raise MotionFormatError(path, "arr_0", f"expected a dict, got {type(data).__name__}")
    return data


def _person(
    path: Path, data: dict, n: int | None, world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    transl = field_array(path, data, "transl", (n, 3))
    n = transl.shape[0]
    orient = field_array(path, data, "global_orient", (n, 3))
    body = field_array(
        path,
        data,
        "body_pose",
        (n, None) if np.ndim(data.get("body_pose", ())) == 2 else (n, 21, 3),
    ).reshape(n, -1)
    if body.shape[1] != 63:
        raise MotionFormatError(path, "body_pose", f"expected 21 x 3 values, got {body.shape[1]}")
    joints = field_array(path, data, "joints", (n, None, 3))
    if joints.shape[1] < 55:
        raise MotionFormatError(path, "joints", f"need 55+ SMPL-X joints, got {joints.shape[1]}")
    local = axis_angle_to_matrix(np.concatenate([orient[:, None], body.reshape(n, 21, 3)], 1))
    pos, rot = to_our_bodies(joints[:, :22], smpl_global_rotations(local), world)
    left = [BODY_NAMES.index(b) for b in FINGER_BODIES if b.startswith("L_")]
    right = [BODY_NAMES.index(b) for b in FINGER_BODIES if b.startswith("R_")]
    pos[:, left] = joints[:, SMPLX_LEFT_HAND] @ world.T
    pos[:, right] = joints[:, SMPLX_RIGHT_HAND] @ world.T
    return pos, rot


def read_core4d_sequence(
    folder: str | Path,
    fps: float,
    up_axis: str,
    object_name: str,
    surface_points: np.ndarray | None = None,
    allow_pickle: bool = False,
    object_pose_file: str = "object_poses.npy",
) -> Clip:
    """One CORE4D sequence folder as a two-person clip.

    :param fps: the recording's frame rate (CORE4D does not document it)
    :param up_axis: ``"y"`` or ``"z"``, the source world's up axis
    :param object_name: the object's name in the dataset's table
    :param surface_points: the object's surface points (for contact labels); zeros when None
    """
    folder = Path(folder)
    check_fps(folder, fps)
    if up_axis not in UP_AXES:
        raise MotionFormatError(folder, "up_axis", f"must be one of {UP_AXES}, got {up_axis!r}")
    world = world_to_z_up(up_axis)
    pose_path = folder / object_pose_file
    if not pose_path.exists():
        raise MotionFormatError(folder, object_pose_file, "missing file")
    try:
        obj_tf = np.load(pose_path, allow_pickle=False)
    except Exception as exc:
        raise MotionFormatError(pose_path, "<file>", f"not a plain .npy array ({exc})") from exc
    obj_tf = field_array(pose_path, {"poses": obj_tf}, "poses", (None, 4, 4))
    n = obj_tf.shape[0]
    if n < 2:
        raise MotionFormatError(pose_path, "poses", f"needs at least 2 frames, got {n}")
    rot = world @ obj_tf[:, :3, :3]
    ortho = np.abs(obj_tf[:, :3, :3] @ np.swapaxes(obj_tf[:, :3, :3], -1, -2) - np.eye(3)).max()
    if ortho > 1e-3:
        raise MotionFormatError(pose_path, "poses", f"rotation part not orthonormal ({ortho:.3g})")
    obj_pos = obj_tf[:, :3, 3] @ world.T
    obj_quat = matrix_to_quat(rot)
    agents = []
    for fname in PERSON_FILES:
        path = folder / fname
        pos, brot = _person(path, _load_person(path, allow_pickle), n, world)
        if surface_points is None:
            labels = np.zeros(pos.shape[:2], np.int8)
        else:
            labels = labels_from_distance(surface_distances(pos, obj_pos, obj_quat, surface_points))
        agents.append(
            AgentMotion(
                BODY_NAMES,
                pos,
                matrix_to_quat(brot),
                labels,
                local_angles(brot),
                skeleton="smplx_subject",
            )
        )
    return Clip(
        folder.name,
        float(fps),
        agents,
        object_name,
        obj_pos,
        obj_quat,
        subset=object_name,
        meta={
            "source": "core4d",
            "folder": str(folder),
            "fps_given": fps,
            "up_axis_given": up_axis,
            "contact_labels": "derived" if surface_points is not None else "none",
        },
    )
