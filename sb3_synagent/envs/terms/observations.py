"""Observation terms: small pure functions of arrays, composed by name.

Every term maps an :class:`ObsContext` (the simulated state and the reference, ``N`` agents,
``B`` bodies) to an ``(N, D)`` block, in each agent's heading frame (origin at its root on the
ground plane, x along its facing direction, z up). ``OBSERVATION_TERMS`` lists them; the
environment concatenates the blocks named in its config, in that order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sb3_synagent.common.rotations import quat_to_matrix

IG_DECAY = 5.0


@dataclass
class ObsContext:
    """What the observation terms read (world frame unless said otherwise).

    :param body_pos: ``(N, B, 3)``; ``body_quat``: ``(N, B, 4)``
    :param body_linvel: ``(N, B, 3)``; ``body_angvel``: ``(N, B, 3)``
    :param contact: ``(N, B)`` 0/1 simulated contact with the object
    :param object_pos: ``(3,)``; ``object_quat``: ``(4,)``; ``object_linvel``,
        ``object_angvel``: ``(3,)``
    :param ig: ``(N, B, 3)`` vectors body -> nearest object surface point
    :param ref_*: the same for the reference at the current step; ``next_*`` one step ahead
    :param traj: ``(T, 3)`` the next T target object positions (trajectory task)
    :param body_mat: ``(N, B, 3, 3)``, ``object_mat``: ``(3, 3)`` (and ``next_*_mat``): the
        rotation matrices of the quaternions when the caller has them already (MuJoCo's
        ``xmat``, a precomputed reference); computed from the quaternions otherwise
    """

    body_pos: np.ndarray
    body_quat: np.ndarray
    body_linvel: np.ndarray
    body_angvel: np.ndarray
    contact: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray
    object_linvel: np.ndarray
    object_angvel: np.ndarray
    ig: np.ndarray
    ref_body_pos: np.ndarray | None = None
    ref_object_pos: np.ndarray | None = None
    ref_ig: np.ndarray | None = None
    next_body_pos: np.ndarray | None = None
    next_body_quat: np.ndarray | None = None
    next_object_pos: np.ndarray | None = None
    next_object_quat: np.ndarray | None = None
    next_ig: np.ndarray | None = None
    traj: np.ndarray | None = None
    body_mat: np.ndarray | None = None
    object_mat: np.ndarray | None = None
    next_body_mat: np.ndarray | None = None
    next_object_mat: np.ndarray | None = None
    _frame: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    _local: dict[str, np.ndarray] | None = None

    def frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(origin (N, 3), inverse heading quaternion (N, 4), cos (N,), sin (N,))`` of each
        agent's heading, computed once."""
        if self._frame is None:
            self._frame = heading_frame(self.body_pos[:, 0], self.body_quat[:, 0])
        return self._frame

    def local(self) -> dict[str, np.ndarray]:
        """Every vector and rotation the terms use, in the heading frames, computed in one
        batch (a few large array operations instead of many small ones: on arrays this size
        numpy's per-call cost dominates)."""
        if self._local is None:
            self._local = _localize(self)
        return self._local


def heading_frame(root_pos: np.ndarray, root_quat: np.ndarray):
    """Origin on the ground under each root, the quaternion undoing its heading, and the
    heading's cosine and sine.

    :param root_pos: ``(N, 3)``; ``root_quat``: ``(N, 4)``
    """
    w, x, y, z = root_quat[:, 0], root_quat[:, 1], root_quat[:, 2], root_quat[:, 3]
    fx, fy = 1 - 2 * (y * y + z * z), 2 * (x * y + w * z)  # the body's forward axis
    norm = np.maximum(np.sqrt(fx * fx + fy * fy), 1e-9)
    c, s = fx / norm, fy / norm
    inv = np.zeros((len(c), 4))
    inv[:, 0] = np.sqrt(np.maximum(0.5 * (1 + c), 0.0))  # cos(-yaw / 2)
    inv[:, 3] = -np.copysign(np.sqrt(np.maximum(0.5 * (1 - c), 0.0)), s)  # sin(-yaw / 2)
    origin = root_pos * np.array([1.0, 1.0, 0.0])
    return origin, inv, c, s


def unyaw(c: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate ``(N, K, 3)`` world vectors by minus each agent's heading (about z)."""
    c, s = c[:, None], s[:, None]
    x, y = v[..., 0], v[..., 1]
    out = np.empty(v.shape)
    out[..., 0] = c * x + s * y
    out[..., 1] = c * y - s * x
    out[..., 2] = v[..., 2]
    return out


def _localize(ctx: ObsContext) -> dict[str, np.ndarray]:
    """One batch: every vector (and the columns of every rotation matrix, which turn like
    vectors) into the heading frames."""
    o, _, c, s = ctx.frame()
    n, b = ctx.body_pos.shape[:2]
    with_ref = ctx.next_body_pos is not None
    # rotations: world matrices of the bodies and the object (and their next reference)
    mats = np.empty((n, 2 * (b + 1) if with_ref else b + 1, 3, 3))
    mats[:, :b] = _mat(ctx.body_mat, ctx.body_quat)
    mats[:, b] = _mat(ctx.object_mat, ctx.object_quat)
    if with_ref:
        mats[:, b + 1:-1] = _mat(ctx.next_body_mat, ctx.next_body_quat)
        mats[:, -1] = _mat(ctx.next_object_mat, ctx.next_object_quat)
    cols = six_d(mats[:, : b + 1]).reshape(n, 2 * (b + 1), 3)  # columns turn like vectors
    objv = np.empty((n, 5 if with_ref else 3, 3))
    objv[:, 0], objv[:, 1], objv[:, 2] = ctx.object_pos - o, ctx.object_linvel, ctx.object_angvel
    vec = [("body_pos", ctx.body_pos - o[:, None]), ("body_vel", ctx.body_linvel),
           ("body_angvel", ctx.body_angvel), ("ig", ctx.ig), ("object", objv),
           ("rot_cols", cols)]
    if with_ref:
        objv[:, 3], objv[:, 4] = ctx.next_object_pos - o, ctx.object_pos - ctx.ref_object_pos
        vec += [("ref_body_pos", ctx.next_body_pos - o[:, None]),
                ("dev_body_pos", ctx.body_pos - ctx.ref_body_pos), ("ref_ig", ctx.next_ig),
                ("dev_ig", ctx.ig - ctx.ref_ig)]
    if ctx.traj is not None:
        vec.append(("trajectory", ctx.traj[None] - o[:, None]))
    local = unyaw(c, s, np.concatenate([v for _, v in vec], axis=1))
    out, at = {}, 0
    for k, v in vec:
        out[k] = local[:, at:at + v.shape[1]]
        at += v.shape[1]
    rot = out.pop("rot_cols").reshape(n, b + 1, 6)
    out["body_rot"], out["object_rot"] = rot[:, :b], rot[:, b:]
    obj = out.pop("object")
    out["object_pos"], out["object_vel"], out["object_angvel"] = obj[:, :1], obj[:, 1:2], obj[:, 2:3]
    if with_ref:
        out["ref_object_pos"], out["dev_object"] = obj[:, 3:4], obj[:, 4:5]
        # rotation from each simulated body (and the object) to its next reference: R' R^T
        rel = np.einsum("nkij,nklj->nkil", mats[:, b + 1:], mats[:, : b + 1])
        six = six_d(rel)
        out["ref_body_rot"], out["ref_object_rot"] = six[:, :b], six[:, b:]
    return out


def _mat(mat: np.ndarray | None, quat: np.ndarray) -> np.ndarray:
    return mat if mat is not None else quat_to_matrix(quat, unit=True)


def six_d(mats: np.ndarray) -> np.ndarray:
    """Continuous 6-D rotation code of matrices ``(..., 3, 3)``: their first two columns."""
    return np.swapaxes(mats[..., :, :2], -1, -2).reshape(*mats.shape[:-2], 6)


def encode_ig(v: np.ndarray) -> np.ndarray:
    """Interaction-graph vectors as direction times ``exp(-5 |v|)``: near contacts dominate."""
    n = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    return v / np.maximum(n, 1e-9) * np.exp(-IG_DECAY * n)


def _flat(x: np.ndarray) -> np.ndarray:
    return x.reshape(x.shape[0], -1)


def body_pos(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` body positions relative to the agent's root on the ground."""
    return _flat(ctx.local()["body_pos"])


def body_rot(ctx: ObsContext) -> np.ndarray:
    """``(N, 6B)`` body orientations (6-D code)."""
    return _flat(ctx.local()["body_rot"])


def body_vel(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` body linear velocities."""
    return _flat(ctx.local()["body_vel"])


def body_angvel(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` body angular velocities."""
    return _flat(ctx.local()["body_angvel"])


def contact(ctx: ObsContext) -> np.ndarray:
    """``(N, B)`` 0/1 contact with the object."""
    return ctx.contact.astype(np.float64)


def object_state(ctx: ObsContext) -> np.ndarray:
    """``(N, 15)`` object position, orientation (6-D), linear and angular velocity."""
    loc = ctx.local()
    return np.concatenate([loc["object_pos"][:, 0], loc["object_rot"][:, 0],
                           loc["object_vel"][:, 0], loc["object_angvel"][:, 0]], axis=1)


def interaction_graph(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` encoded vectors from each body to the nearest object surface point."""
    return _flat(encode_ig(ctx.local()["ig"]))


def ref_body_pos(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` next reference body positions relative to the current simulated root."""
    return _flat(ctx.local()["ref_body_pos"])


def ref_body_rot(ctx: ObsContext) -> np.ndarray:
    """``(N, 6B)`` rotation from each simulated body to its next reference orientation."""
    return _flat(ctx.local()["ref_body_rot"])


def ref_object(ctx: ObsContext) -> np.ndarray:
    """``(N, 9)`` next reference object position and rotation from the current one."""
    loc = ctx.local()
    return np.concatenate([loc["ref_object_pos"][:, 0], loc["ref_object_rot"][:, 0]], axis=1)


def ref_ig(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` the reference interaction graph one step ahead, encoded."""
    return _flat(encode_ig(ctx.local()["ref_ig"]))


def dev_body_pos(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` simulated minus reference body positions (current step)."""
    return _flat(ctx.local()["dev_body_pos"])


def dev_object(ctx: ObsContext) -> np.ndarray:
    """``(N, 3)`` simulated minus reference object position."""
    return ctx.local()["dev_object"][:, 0]


def dev_ig(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` simulated minus reference interaction graph."""
    return _flat(ctx.local()["dev_ig"])


def trajectory(ctx: ObsContext) -> np.ndarray:
    """``(N, 3T)`` the next T target object positions relative to each agent."""
    return _flat(ctx.local()["trajectory"])


ObsTerm = Callable[[ObsContext], np.ndarray]
OBSERVATION_TERMS: dict[str, ObsTerm] = {
    "body_pos": body_pos, "body_rot": body_rot, "body_vel": body_vel,
    "body_angvel": body_angvel, "contact": contact, "object": object_state,
    "ig": interaction_graph, "ref_body_pos": ref_body_pos, "ref_body_rot": ref_body_rot,
    "ref_object": ref_object, "ref_ig": ref_ig, "dev_body_pos": dev_body_pos,
    "dev_object": dev_object, "dev_ig": dev_ig, "trajectory": trajectory,
}
AGENT_TERMS = ("body_pos", "body_rot", "body_vel", "body_angvel", "contact")
OBJECT_TERMS = ("object", "ig")
IMITATION_OBS = AGENT_TERMS + OBJECT_TERMS + (
    "ref_body_pos", "ref_body_rot", "ref_object", "ref_ig", "dev_body_pos", "dev_object",
    "dev_ig")
TRAJECTORY_OBS = AGENT_TERMS + OBJECT_TERMS + ("trajectory",)


def compose(ctx: ObsContext, names: tuple[str, ...]) -> np.ndarray:
    """``(N, D)`` float32 concatenation of the named terms."""
    return np.concatenate([OBSERVATION_TERMS[n](ctx) for n in names], axis=1).astype(np.float32)
