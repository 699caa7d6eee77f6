"""The reference an episode tracks: a clip expressed on the simulated agents, at control rate.

A clip made for the agent's own body is used as it is. A clip made for another body is either
retargeted first (``synagent retarget``) or, with ``transfer="direct"``, used by copying its
joint rotations onto the agent's skeleton (the paper's failing baseline), with a warning.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.common.rotations import (
    quat_conj,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_to_matrix,
)
from sb3_synagent.motion.clip import AgentMotion, Clip
from sb3_synagent.retarget.direct import direct_transfer

log = logging.getLogger(__name__)


@dataclass
class Reference:
    """Reference arrays, ``T`` control steps, ``N`` agents, ``B`` bodies, ``J = 3 (B - 1)``.

    :param body_pos: ``(T, N, B, 3)``; ``body_quat``: ``(T, N, B, 4)``
    :param body_linvel: ``(T, N, B, 3)``; ``body_angvel``: ``(T, N, B, 3)`` world frame
    :param joint_angles: ``(T, N, J)`` hinge targets in actuator order
    :param joint_vel: ``(T, N, J)``
    :param contact: ``(T, N, B)`` labels in {-1, 0, 1}
    :param object_pos: ``(T, 3)``; ``object_quat``: ``(T, 4)``; velocities ``(T, 3)`` world
    :param ig: ``(T, N, B, 3)`` world vectors from each body to the nearest surface point
    :param body_mat: ``(T, N, B, 3, 3)``, ``object_mat``: ``(T, 3, 3)`` rotation matrices of the
        quaternions (computed once per clip, not per step)
    """

    clip_name: str
    dt: float
    body_pos: np.ndarray
    body_quat: np.ndarray
    body_linvel: np.ndarray
    body_angvel: np.ndarray
    joint_angles: np.ndarray
    joint_vel: np.ndarray
    contact: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray
    object_linvel: np.ndarray
    object_angvel: np.ndarray
    ig: np.ndarray
    body_mat: np.ndarray | None = None
    object_mat: np.ndarray | None = None

    def __post_init__(self):
        # contiguous per-step slices: the compiled terms read them without copies
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray):
                setattr(self, name, np.ascontiguousarray(value))
        if self.body_mat is None:
            self.body_mat = quat_to_matrix(self.body_quat, unit=True)
        if self.object_mat is None:
            self.object_mat = quat_to_matrix(self.object_quat, unit=True)

    @property
    def n_steps(self) -> int:
        return int(self.object_pos.shape[0])

    def with_object_path(self, path: np.ndarray, name: str | None = None) -> Reference:
        """This reference with the object's positions replaced by ``path`` ``(T, 3)`` (a
        commanded trajectory): every other array cut or held at its last step to ``T`` steps
        (the agents' parts are what teachers read, never the trajectory student), the
        object's velocities from the new positions."""
        path = np.asarray(path, np.float64)
        if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
            raise ValueError(f"an object path is (T >= 2, 3) positions, got shape {path.shape}")
        idx = np.minimum(np.arange(len(path)), self.n_steps - 1)
        fields = {
            k: v[idx]
            for k, v in vars(self).items()
            if isinstance(v, np.ndarray) and len(v) == self.n_steps
        }
        still = idx[1:] == idx[:-1]  # held steps: no motion but the path's
        for k in ("body_linvel", "body_angvel", "joint_vel", "object_angvel"):
            fields[k][1:][still] = 0.0
        fields["object_pos"] = path
        fields["object_linvel"] = np.gradient(path, axis=0) / self.dt
        return Reference(name or self.clip_name, self.dt, **fields)


def resample(x: np.ndarray, src_fps: float, dst_fps: float, kind: str = "linear") -> np.ndarray:
    """Resample along axis 0 from ``src_fps`` to ``dst_fps`` (``linear``, ``quat`` or
    ``nearest``)."""
    if abs(src_fps - dst_fps) < 1e-9:
        return x
    n = x.shape[0]
    t = np.arange(0.0, (n - 1) / src_fps + 1e-9, 1.0 / dst_fps) * src_fps
    i0 = np.clip(np.floor(t).astype(int), 0, n - 1)
    i1 = np.clip(i0 + 1, 0, n - 1)
    w = (t - i0).reshape(-1, *([1] * (x.ndim - 1)))
    if kind == "nearest":
        return x[np.where(w.reshape(-1) < 0.5, i0, i1)]
    if kind == "quat":
        b = x[i1] * np.sign(np.sum(x[i0] * x[i1], axis=-1, keepdims=True) + 1e-12)
        return quat_normalize((1 - w) * x[i0] + w * b)
    return (1 - w) * x[i0] + w * x[i1]


def angular_velocity(quat: np.ndarray, fps: float) -> np.ndarray:
    """World angular velocities ``(T, ..., 3)`` of a quaternion sequence (central differences)."""
    dq = quat_mul(quat[1:], quat_conj(quat[:-1]))
    dq = dq * np.sign(dq[..., :1] + 1e-12)
    s = np.linalg.norm(dq[..., 1:], axis=-1, keepdims=True)
    angle = 2 * np.arctan2(s, dq[..., :1])
    w = np.where(s > 1e-12, dq[..., 1:] / np.maximum(s, 1e-12) * angle, 0.0) * fps
    out = np.empty(quat.shape[:-1] + (3,))
    out[0], out[-1] = w[0], w[-1]
    out[1:-1] = 0.5 * (w[1:] + w[:-1])
    return out


def _same_body(agent: AgentMotion, skel: Skeleton) -> bool:
    return (
        agent.skeleton == "synagent"
        and agent.shape is not None
        and np.allclose(agent.shape, skel.shape, atol=1e-6)
    )


def agent_reference(
    agent: AgentMotion, skel: Skeleton, transfer: str, clip_name: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Positions, quaternions, hinge angles and labels of one agent on ``skel``'s bodies."""
    sel = [agent.body_index(n) for n in skel.names]
    if agent.joint_angles is None and not _same_body(agent, skel):
        raise ValueError(
            f"clip '{clip_name}': no joint angles to transfer; retarget it first "
            "('synagent retarget')"
        )
    angles = None if agent.joint_angles is None else agent.joint_angles[:, [i - 1 for i in sel[1:]]]
    labels = agent.contact[:, sel]
    if _same_body(agent, skel):
        return agent.body_pos[:, sel], agent.body_quat[:, sel], angles, labels  # type: ignore[return-value]
    if transfer != "direct":
        raise ValueError(
            f"clip '{clip_name}' was made for skeleton '{agent.skeleton}' with another shape "
            "than the agent's: retarget it ('synagent retarget') or pass transfer='direct' to "
            "copy its joint rotations onto the agent"
        )
    warnings.warn(
        f"clip '{clip_name}': copying joint rotations of a '{agent.skeleton}' body "
        "onto the agent (transfer='direct'); hand contacts will be off, retargeting "
        "keeps them",
        stacklevel=3,
    )
    moved = direct_transfer(agent, skel)
    assert moved.joint_angles is not None  # direct transfer always sets them
    return moved.body_pos, moved.body_quat, moved.joint_angles, moved.contact


def build_reference(
    clip: Clip,
    skeletons: list[Skeleton],
    surface_points: np.ndarray,
    control_hz: float,
    transfer: str = "retargeted",
) -> Reference:
    """The episode reference of ``clip`` for agents with ``skeletons``."""
    if clip.n_agents != len(skeletons):
        raise ValueError(
            f"clip '{clip.name}' has {clip.n_agents} agent(s), the scene "
            f"{len(skeletons)}; duplicate single-person clips for two agents"
        )
    parts = [agent_reference(a, s, transfer, clip.name) for a, s in zip(clip.agents, skeletons)]
    fps = clip.fps
    pos = resample(np.stack([p[0] for p in parts], 1), fps, control_hz)
    quat = resample(np.stack([p[1] for p in parts], 1), fps, control_hz, "quat")
    ang = resample(np.stack([p[2].reshape(len(p[2]), -1) for p in parts], 1), fps, control_hz)
    labels = resample(np.stack([p[3] for p in parts], 1), fps, control_hz, "nearest")
    opos = resample(clip.object_pos, fps, control_hz)
    oquat = resample(clip.object_quat, fps, control_hz, "quat")
    tree = cKDTree(surface_points)
    rel = quat_rotate(quat_conj(oquat)[:, None, None], pos - opos[:, None, None])
    _, idx = tree.query(rel.reshape(-1, 3))
    nearest = surface_points[idx].reshape(rel.shape)
    ig = quat_rotate(oquat[:, None, None], nearest - rel)
    grad = lambda x: np.gradient(x, axis=0) * control_hz  # noqa: E731
    # hinge angles wrap at +-pi: differentiate the unwrapped sequence
    return Reference(
        clip.name,
        1.0 / control_hz,
        pos,
        quat,
        grad(pos),
        angular_velocity(quat, control_hz),
        ang,
        grad(np.unwrap(ang, axis=0)),
        labels.astype(np.int8),
        opos,
        oquat,
        grad(opos),
        angular_velocity(oquat, control_hz),
        ig,
    )
