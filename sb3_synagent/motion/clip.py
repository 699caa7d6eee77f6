"""The motion clip: N people and one object over T frames, in one convention.

Quaternions are ``w x y z``; z is up; metres; world frame. A clip stores per agent the world
position and rotation of every body, hinge angles when they are known in our x-y-z convention,
the skeleton and shape the motion belongs to, and ternary contact labels (+1 must touch, -1 must
not touch, 0 don't care). Native storage is one ``.npz`` per clip, never pickled.
"""

from __future__ import annotations

import functools
import json
import threading
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from sb3_synagent.common.io import atomic_save_npz

CLIP_FORMAT_VERSION = 1
FPS_RANGE = (5.0, 480.0)
QUAT_TOLERANCE = 1e-3


class MotionFormatError(ValueError):
    """Bad motion data; the message names the file and the field."""

    def __init__(self, source: str | Path, field_name: str, problem: str):
        self.source = str(source)
        self.field = field_name
        self.problem = problem
        super().__init__(f"{source}: field '{field_name}': {problem}")


@dataclass
class AgentMotion:
    """One person's motion.

    :param body_names: ``B`` body names (our naming), root first
    :param body_pos: ``(T, B, 3)`` world positions of the bodies' joints
    :param body_quat: ``(T, B, 4)`` world rotations of the bodies, ``w x y z``
    :param contact: ``(T, B)`` int8 labels in {-1, 0, +1}
    :param joint_angles: ``(T, B-1, 3)`` hinge angles (x, y, z) of the non-root bodies, or None
    :param skeleton: name of the skeleton the motion was made on (``synagent`` for our own
        humanoid, else the source's, e.g. ``smplx_subject``)
    :param shape: ``(10,)`` our shape vector when the skeleton is ours, else None
    """

    body_names: tuple[str, ...]
    body_pos: np.ndarray
    body_quat: np.ndarray
    contact: np.ndarray
    joint_angles: np.ndarray | None = None
    skeleton: str = "synagent"
    shape: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return int(self.body_pos.shape[0])

    @property
    def root_pos(self) -> np.ndarray:
        return self.body_pos[:, 0]

    @property
    def root_quat(self) -> np.ndarray:
        return self.body_quat[:, 0]

    def body_index(self, name: str) -> int:
        return self.body_names.index(name)


@dataclass
class Clip:
    """A motion clip.

    :param name: unique within its dataset
    :param fps: frames per second
    :param agents: one :class:`AgentMotion` per person
    :param object_name: key of the object in the dataset's object table
    :param object_pos: ``(T, 3)`` object frame origin, world
    :param object_quat: ``(T, 4)`` object orientation, ``w x y z``
    :param subset: group used for per-subset training and tables (e.g. a subject)
    :param meta: source metadata (file, importer, seed...), JSON-serialisable
    """

    name: str
    fps: float
    agents: list[AgentMotion]
    object_name: str
    object_pos: np.ndarray
    object_quat: np.ndarray
    subset: str = "default"
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.object_pos.shape[0])

    @property
    def n_agents(self) -> int:
        return len(self.agents)

    @property
    def duration(self) -> float:
        return (self.n_frames - 1) / self.fps

    def with_agents(self, agents: list[AgentMotion], **changes: Any) -> Clip:
        return replace(self, agents=agents, **changes)

    def frames(self, start: int, stop: int | None = None) -> Clip:
        """The frames ``[start, stop)`` of this clip (same name)."""
        s = slice(start, stop)
        agents = [
            replace(
                a,
                body_pos=a.body_pos[s],
                body_quat=a.body_quat[s],
                contact=a.contact[s],
                joint_angles=None if a.joint_angles is None else a.joint_angles[s],
            )
            for a in self.agents
        ]
        return replace(
            self, agents=agents, object_pos=self.object_pos[s], object_quat=self.object_quat[s]
        )

    # -- storage -------------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write the clip as ``.npz`` (atomic; no pickled objects)."""
        validate_clip(self, path)
        header = {
            "format_version": CLIP_FORMAT_VERSION,
            "name": self.name,
            "fps": float(self.fps),
            "object_name": self.object_name,
            "subset": self.subset,
            "meta": self.meta,
            "agents": [
                {
                    "body_names": list(a.body_names),
                    "skeleton": a.skeleton,
                    "has_joint_angles": a.joint_angles is not None,
                    "shape": None if a.shape is None else [float(v) for v in a.shape],
                }
                for a in self.agents
            ],
        }
        arrays: dict[str, np.ndarray] = {
            "header": np.array(json.dumps(header)),
            "object_pos": self.object_pos.astype(np.float32),
            "object_quat": self.object_quat.astype(np.float32),
        }
        for i, a in enumerate(self.agents):
            arrays[f"agent{i}_body_pos"] = a.body_pos.astype(np.float32)
            arrays[f"agent{i}_body_quat"] = a.body_quat.astype(np.float32)
            arrays[f"agent{i}_contact"] = a.contact.astype(np.int8)
            if a.joint_angles is not None:
                arrays[f"agent{i}_joint_angles"] = a.joint_angles.astype(np.float32)
        atomic_save_npz(path, **arrays)

    @staticmethod
    def read_header(path: str | Path) -> dict[str, Any]:
        """Only the clip's JSON header (names, skeletons, bodies), without its arrays; read
        once per file version (every scene of a VecEnv checks the same clips)."""
        path = Path(path)
        try:
            st = path.stat()
        except OSError as exc:
            raise MotionFormatError(path, "<file>", f"not a readable clip ({exc})") from exc
        return json.loads(_header_text(str(path), st.st_mtime_ns, st.st_size))

    @classmethod
    def load(cls, path: str | Path) -> Clip:
        """Read a clip written by :meth:`save`, validating every field."""
        path = Path(path)
        try:
            with _NPZ_READ, np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:
            raise MotionFormatError(path, "<file>", f"not a readable .npz ({exc})") from exc
        if "header" not in data:
            raise MotionFormatError(path, "header", "missing")
        try:
            header = json.loads(str(data["header"]))
        except json.JSONDecodeError as exc:
            raise MotionFormatError(path, "header", f"not JSON ({exc})") from exc
        if header.get("format_version") != CLIP_FORMAT_VERSION:
            raise MotionFormatError(
                path,
                "header.format_version",
                f"expected {CLIP_FORMAT_VERSION}, got {header.get('format_version')}",
            )
        agents = []
        for i, info in enumerate(header.get("agents", [])):

            def get(key: str, i: int = i) -> np.ndarray:
                k = f"agent{i}_{key}"
                if k not in data:
                    raise MotionFormatError(path, k, "missing")
                return data[k].astype(np.float64 if key != "contact" else np.int8)

            agents.append(
                AgentMotion(
                    tuple(info["body_names"]),
                    get("body_pos"),
                    get("body_quat"),
                    get("contact"),
                    get("joint_angles") if info.get("has_joint_angles") else None,
                    info.get("skeleton", "synagent"),
                    None if info.get("shape") is None else np.asarray(info["shape"], np.float64),
                )
            )
        for key in ("object_pos", "object_quat"):
            if key not in data:
                raise MotionFormatError(path, key, "missing")
        clip = cls(
            header["name"],
            float(header["fps"]),
            agents,
            header["object_name"],
            data["object_pos"].astype(np.float64),
            data["object_quat"].astype(np.float64),
            header.get("subset", "default"),
            header.get("meta", {}),
        )
        validate_clip(clip, path)
        return clip


#: One clip file read at a time: numpy parses each array's header with ``ast.literal_eval``,
#: and CPython 3.11's AST state is not thread-safe (scenes reset on physics threads load clips
#: side by side: "SystemError: AST constructor recursion depth mismatch" seen in CI).
_NPZ_READ = threading.RLock()


@functools.lru_cache(maxsize=4096)
def _header_text(path: str, mtime_ns: int, size: int) -> str:
    """A clip file's header JSON, cached by path and version (mtime and size in the key)."""
    try:
        with _NPZ_READ, np.load(path, allow_pickle=False) as z:
            return str(z["header"])
    except KeyError:
        raise MotionFormatError(path, "header", "missing") from None
    except Exception as exc:
        raise MotionFormatError(path, "<file>", f"not a readable clip ({exc})") from exc


def check_array(source, name: str, arr: np.ndarray | None, shape: tuple) -> None:
    """Raise unless ``arr`` has ``shape`` (None = any size) and only finite values."""
    if arr is None:
        raise MotionFormatError(source, name, "missing")
    if arr.ndim != len(shape) or any(s is not None and a != s for a, s in zip(arr.shape, shape)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise MotionFormatError(source, name, f"shape {tuple(arr.shape)}, expected {want}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argwhere(~np.isfinite(arr))[0][0])
        raise MotionFormatError(source, name, f"contains NaN or Inf (first at index {bad})")


def check_unit_quats(source, name: str, q: np.ndarray, tol: float = QUAT_TOLERANCE) -> None:
    """Raise unless every quaternion of ``q`` has norm 1 within ``tol``."""
    err = np.abs(np.linalg.norm(q, axis=-1) - 1.0)
    if np.any(err > tol):
        frame = int(np.argwhere(err > tol)[0][0])
        raise MotionFormatError(
            source,
            name,
            f"non-unit quaternion (|q| off by {err.max():.3g}, first at frame {frame})",
        )


def check_fps(source, fps: float) -> None:
    if not (np.isfinite(fps) and FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        raise MotionFormatError(
            source, "fps", f"{fps} is outside {FPS_RANGE[0]:g}-{FPS_RANGE[1]:g} frames per second"
        )


def validate_clip(clip: Clip, source: str | Path = "<clip>") -> None:
    """Check shapes, finiteness, unit quaternions, fps and labels; raise MotionFormatError."""
    check_fps(source, clip.fps)
    t = clip.n_frames
    if t < 2:
        raise MotionFormatError(source, "object_pos", f"needs at least 2 frames, got {t}")
    check_array(source, "object_pos", clip.object_pos, (t, 3))
    check_array(source, "object_quat", clip.object_quat, (t, 4))
    check_unit_quats(source, "object_quat", clip.object_quat)
    if not clip.agents:
        raise MotionFormatError(source, "agents", "a clip needs at least one agent")
    for i, a in enumerate(clip.agents):
        b = len(a.body_names)
        check_array(source, f"agent{i}_body_pos", a.body_pos, (t, b, 3))
        check_array(source, f"agent{i}_body_quat", a.body_quat, (t, b, 4))
        check_unit_quats(source, f"agent{i}_body_quat", a.body_quat)
        check_array(source, f"agent{i}_contact", a.contact, (t, b))
        if not np.isin(a.contact, (-1, 0, 1)).all():
            raise MotionFormatError(source, f"agent{i}_contact", "labels must be -1, 0 or +1")
        if a.joint_angles is not None:
            check_array(source, f"agent{i}_joint_angles", a.joint_angles, (t, b - 1, 3))
        if a.shape is not None:
            check_array(source, f"agent{i}_shape", np.asarray(a.shape), (10,))
