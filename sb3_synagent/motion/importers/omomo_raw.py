"""OMOMO's raw release: ``{train,test}_diffusion_manip_seq_joints24.p`` (joblib pickles).

Per sequence: ``seq_name`` (``sub<k>_<object>_<NNN>``), ``betas`` (1, 16), ``gender``, ``trans``
(T, 3) = the pelvis joint, ``root_orient`` (T, 3) and ``pose_body`` (T, 63) axis-angle in SMPL's
y-up canonical body frame with a z-up world, ``rest_offsets`` (24, 3) joint offsets of the
subject, ``obj_trans`` (T, 3, 1), ``obj_rot`` (T, 3, 3), ``obj_scale`` (T,). Joint positions come
from FK with the subject's own rest offsets, so no SMPL-X model file is needed. The object mesh is
used scaled by ``obj_scale``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sb3_synagent.body.skeleton import BODY_NAMES
from sb3_synagent.common.rotations import axis_angle_to_matrix, matrix_to_quat
from sb3_synagent.motion.clip import AgentMotion, Clip, MotionFormatError, check_fps
from sb3_synagent.motion.contacts import labels_from_distance, surface_distances
from sb3_synagent.motion.importers.base import (
    ImportReport,
    field_array,
    require_pickle_opt_in,
)
from sb3_synagent.motion.importers.smpl import (
    local_angles,
    pose_fingers,
    smpl_fk,
    smpl_global_rotations,
    to_our_bodies,
    world_to_z_up,
)

#: (object name, scale) -> (P, 3) surface points of the scaled object in its own frame
PointsLookup = Callable[[str, float], np.ndarray]


def _load_joblib(path: Path, allow_pickle: bool) -> Any:
    require_pickle_opt_in(path, allow_pickle, "OMOMO raw (joblib)")
    import joblib

    try:
        return joblib.load(path)
    except Exception as exc:
        raise MotionFormatError(path, "<file>", f"not a readable joblib file ({exc})") from exc


def convert_sequence(
    src: str, seq: dict, object_points: PointsLookup | None, fps: float = 30.0
) -> tuple[Clip, float]:
    """One OMOMO sequence as a clip; returns the clip and the object's scale."""
    if not isinstance(seq, dict):
        raise MotionFormatError(src, "<sequence>", f"expected a dict, got {type(seq).__name__}")
    name = seq.get("seq_name")
    if not isinstance(name, str) or name.count("_") < 2:
        raise MotionFormatError(src, "seq_name", "missing or not '<subject>_<object>_<NNN>'")
    where = f"{src}[{name}]"
    subject, obj = name.split("_")[0], name.split("_")[1]
    trans = field_array(where, seq, "trans", (None, 3))
    t = trans.shape[0]
    if t < 2:
        raise MotionFormatError(where, "trans", f"needs at least 2 frames, got {t}")
    root_orient = field_array(where, seq, "root_orient", (t, 3))
    pose_body = field_array(where, seq, "pose_body", (t, 63))
    rest = field_array(where, seq, "rest_offsets", (None, 3))
    if rest.shape[0] < 22:
        raise MotionFormatError(where, "rest_offsets", f"needs 22+ joints, got {rest.shape[0]}")
    obj_trans = field_array(where, seq, "obj_trans", (t, 3, 1))[..., 0]
    obj_rot = field_array(where, seq, "obj_rot", (t, 3, 3))
    scale = field_array(where, seq, "obj_scale", (t,))
    if np.ptp(scale) > 1e-6 * max(1.0, abs(scale[0])) or scale[0] <= 0:
        raise MotionFormatError(where, "obj_scale", "must be positive and constant over time")
    ortho = np.abs(obj_rot @ np.swapaxes(obj_rot, -1, -2) - np.eye(3)).max()
    if ortho > 1e-3 or np.any(np.linalg.det(obj_rot) < 0):
        raise MotionFormatError(where, "obj_rot", f"not rotation matrices (error {ortho:.3g})")
    local = axis_angle_to_matrix(
        np.concatenate([root_orient[:, None], pose_body.reshape(t, 21, 3)], axis=1)
    )
    rot_smpl = smpl_global_rotations(local)
    pos22 = smpl_fk(trans, rot_smpl, rest[:22])
    pos, rot = to_our_bodies(pos22, rot_smpl, world_to_z_up("z"))
    pos = pose_fingers(pos, rot)
    object_quat = matrix_to_quat(obj_rot)
    if object_points is None:
        labels = np.zeros((t, len(BODY_NAMES)), np.int8)
    else:
        dist = surface_distances(pos, obj_trans, object_quat, object_points(obj, float(scale[0])))
        labels = labels_from_distance(dist)
    agent = AgentMotion(
        BODY_NAMES,
        pos,
        matrix_to_quat(rot),
        labels,
        local_angles(rot),
        skeleton="smpl_subject",
        shape=None,
    )
    betas = np.asarray(seq.get("betas", np.zeros((1, 16))), np.float64).reshape(-1).tolist()
    meta = {
        "source": "omomo_raw",
        "file": Path(src).name,
        "subject": subject,
        "gender": str(seq.get("gender", "")),
        "betas": betas,
        "contact_labels": "derived" if object_points is not None else "none",
    }
    return Clip(name, fps, [agent], obj, obj_trans, object_quat, subject, meta), float(scale[0])


def read_omomo_raw(
    path: str | Path,
    allow_pickle: bool = False,
    known_objects: set[str] | None = None,
    object_points: PointsLookup | None = None,
    strict: bool = False,
    fps: float = 30.0,
) -> tuple[ImportReport, dict[str, float]]:
    """All sequences of one OMOMO joblib file.

    :param allow_pickle: required opt-in: the file is a pickle
    :param object_points: (object name, scale) -> ``(P, 3)`` surface points (contact labels)
    :return: the report (bad sequences listed, not fatal unless ``strict``) and the scale of
        each object seen
    """
    path = Path(path)
    check_fps(path, fps)
    data = _load_joblib(path, allow_pickle)
    if not isinstance(data, dict):
        raise MotionFormatError(
            path, "<file>", f"expected a dict of sequences, got {type(data).__name__}"
        )
    report = ImportReport()
    scales: dict[str, float] = {}
    for key, seq in data.items():
        try:
            name = seq.get("seq_name", "") if isinstance(seq, dict) else ""
            obj = name.split("_")[1] if name.count("_") >= 2 else ""
            if known_objects is not None and obj and obj not in known_objects:
                raise MotionFormatError(f"{path}[{name}]", "seq_name", f"unknown object '{obj}'")
            clip, scale = convert_sequence(str(path), seq, object_points, fps)
            scales[clip.object_name] = scale
            report.clips.append(clip)
        except (MotionFormatError, ValueError, KeyError) as exc:
            if strict:
                raise
            report.failures.append((f"{path}[{key}]", str(exc)))
    return report, scales
