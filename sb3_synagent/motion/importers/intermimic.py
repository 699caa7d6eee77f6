"""InterMimic's processed OMOMO tensors: ``(T, 591)`` float tensors saved with ``torch.save``.

Column layout (checked on the real files, see ``../shared/data/omomo_intermimic/README.md``):
root position 0:3, root quaternion 3:7 (x y z w), per-body local rotations 9:162 as exponential
maps (51 bodies x 3, our body order; they reproduce the stored body quaternions exactly),
body positions 162:318, object position 318:321, object quaternion 321:325 (x y z w), object
contact 330, per-body contact labels 331:383, body quaternions 383:591 (x y z w).
The finger slots of the position block do not follow the body order, so finger positions are
recomputed from the wrist pose and the recorded finger rotations (our template hand).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from sb3_synagent.body.kinematics import hinge_angles
from sb3_synagent.body.skeleton import BODY_NAMES, FINGER_BODIES, parent_indices
from sb3_synagent.common.rotations import (
    axis_angle_to_matrix,
    matrix_to_quat,
    quat_from_xyzw,
    quat_normalize,
    quat_to_matrix,
)
from sb3_synagent.motion.clip import (
    AgentMotion,
    Clip,
    MotionFormatError,
    check_fps,
    check_unit_quats,
)
from sb3_synagent.motion.importers.smpl import pose_fingers

N_COLUMNS = 591
_NAME = re.compile(r"^(?P<subject>[A-Za-z0-9]+)_(?P<object>[A-Za-z0-9]+)_(?P<index>\d+)$")
COLUMNS = {
    "root_pos": slice(0, 3),
    "root_quat_xyzw": slice(3, 7),
    "local_rot_expmap": slice(9, 162),
    "body_pos": slice(162, 318),
    "object_pos": slice(318, 321),
    "object_quat_xyzw": slice(321, 325),
    "object_contact": slice(330, 331),
    "contact_labels": slice(331, 383),
    "body_quat_xyzw": slice(383, 591),
}


def _load_tensor(path: Path) -> np.ndarray:
    import torch

    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise MotionFormatError(
            path,
            "<file>",
            f"not a tensor file readable with weights_only=True ({type(exc).__name__}: {exc})",
        ) from exc
    if not isinstance(data, torch.Tensor):
        raise MotionFormatError(path, "<file>", f"expected one tensor, got {type(data).__name__}")
    return data.detach().to(torch.float64).numpy()


def parse_name(path: Path) -> tuple[str, str]:
    """``(subject, object)`` from ``<subject>_<object>_<NNN>.pt``."""
    m = _NAME.match(path.stem)
    if not m:
        raise MotionFormatError(
            path,
            "<file name>",
            "expected '<subject>_<object>_<NNN>.pt' (e.g. sub2_woodchair_003.pt)",
        )
    return m["subject"], m["object"]


def read_intermimic(
    path: str | Path,
    known_objects: set[str] | None = None,
    fps: float = 30.0,
    object_name: str | None = None,
) -> Clip:
    """Read one InterMimic ``.pt`` clip.

    :param known_objects: object names the dataset can resolve; ``None`` accepts any
    :param object_name: overrides the object named by the file name
    """
    path = Path(path)
    subject, obj = parse_name(path)
    obj = object_name or obj
    if known_objects is not None and obj not in known_objects:
        raise MotionFormatError(
            path,
            "object",
            f"unknown object '{obj}' (known: {', '.join(sorted(known_objects)) or 'none'})",
        )
    check_fps(path, fps)
    x = _load_tensor(path)
    if x.ndim != 2 or x.shape[1] != N_COLUMNS:
        raise MotionFormatError(
            path, "<tensor>", f"shape {tuple(x.shape)}, expected (T, {N_COLUMNS})"
        )
    if x.shape[0] < 2:
        raise MotionFormatError(path, "<tensor>", f"needs at least 2 frames, got {x.shape[0]}")
    for name, cols in COLUMNS.items():
        block = x[:, cols]
        if not np.all(np.isfinite(block)):
            frame = int(np.argwhere(~np.isfinite(block))[0][0])
            raise MotionFormatError(
                path,
                f"{name} (columns {cols.start}:{cols.stop})",
                f"contains NaN or Inf (first at frame {frame})",
            )
    t = x.shape[0]
    body_q = x[:, COLUMNS["body_quat_xyzw"]].reshape(t, 52, 4)
    for name, q in (
        ("root_quat_xyzw", x[:, 3:7]),
        ("object_quat_xyzw", x[:, 321:325]),
        ("body_quat_xyzw", body_q),
    ):
        check_unit_quats(path, f"{name} (columns {COLUMNS[name].start}:{COLUMNS[name].stop})", q)
    raw_labels = x[:, COLUMNS["contact_labels"]]
    labels = raw_labels.astype(np.int8)
    if not np.isin(raw_labels, (-1.0, 0.0, 1.0)).all():
        raise MotionFormatError(
            path, "contact_labels (columns 331:383)", "labels must be -1, 0 or +1"
        )
    # World rotations from the root and the exponential maps: the same as the stored body
    # quaternions, and they define the finger poses the position block gets wrong.
    parents = parent_indices(BODY_NAMES)
    local = axis_angle_to_matrix(x[:, 9:162].reshape(t, 51, 3))
    rot = np.empty((t, 52, 3, 3))
    rot[:, 0] = quat_to_matrix(quat_from_xyzw(x[:, 3:7]))
    for i in range(1, 52):
        rot[:, i] = rot[:, parents[i]] @ local[:, i - 1]
    pos = x[:, COLUMNS["body_pos"]].reshape(t, 52, 3)
    known = np.array([n not in FINGER_BODIES for n in BODY_NAMES])
    pos = pose_fingers(pos, rot, known)
    agent = AgentMotion(
        BODY_NAMES,
        pos,
        matrix_to_quat(rot),
        labels,
        hinge_angles(local, BODY_NAMES[1:]),
        skeleton="smplx_subject",
        shape=None,
    )
    return Clip(
        path.stem,
        float(fps),
        [agent],
        obj,
        x[:, 318:321].copy(),
        quat_normalize(quat_from_xyzw(x[:, 321:325])),
        subset=subject,
        meta={
            "source": "intermimic",
            "file": path.name,
            "subject": subject,
            "finger_positions": "template hand posed by recorded rotations",
        },
    )
