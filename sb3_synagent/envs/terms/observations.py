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

from sb3_synagent.common.rotations import quat_conj, quat_mul, quat_rotate, quat_to_matrix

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
    _frame: tuple[np.ndarray, np.ndarray] | None = None

    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        """``(origin (N, 3), inverse heading quaternion (N, 4))``, computed once."""
        if self._frame is None:
            self._frame = heading_frame(self.body_pos[:, 0], self.body_quat[:, 0])
        return self._frame


def heading_frame(root_pos: np.ndarray, root_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Origin on the ground under each root and the quaternion undoing its heading.

    :param root_pos: ``(N, 3)``; ``root_quat``: ``(N, 4)``
    """
    fwd = quat_rotate(root_quat, np.array([1.0, 0.0, 0.0]))
    yaw = np.arctan2(fwd[:, 1], fwd[:, 0])
    inv = np.stack([np.cos(-yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw),
                    np.sin(-yaw / 2)], axis=-1)
    origin = root_pos * np.array([1.0, 1.0, 0.0])
    return origin, inv


def _rotate(inv: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate ``(N, ..., 3)`` by per-agent ``(N, 4)`` quaternions."""
    q = inv.reshape(inv.shape[0], *([1] * (v.ndim - 2)), 4)
    return quat_rotate(q, v)


def rot6d(quat: np.ndarray) -> np.ndarray:
    """Continuous 6-D rotation code: the first two matrix columns, ``(..., 6)``."""
    m = quat_to_matrix(quat)
    return np.concatenate([m[..., :, 0], m[..., :, 1]], axis=-1)


def encode_ig(v: np.ndarray) -> np.ndarray:
    """Interaction-graph vectors as direction times ``exp(-5 |v|)``: near contacts dominate."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-9) * np.exp(-IG_DECAY * n)


def _flat(x: np.ndarray) -> np.ndarray:
    return x.reshape(x.shape[0], -1)


def _local_quat(ctx: ObsContext, q: np.ndarray) -> np.ndarray:
    _, inv = ctx.frame()
    return quat_mul(inv[:, None] if q.ndim == 3 else inv, q)


def body_pos(ctx: ObsContext) -> np.ndarray:
    o, inv = ctx.frame()
    return _flat(_rotate(inv, ctx.body_pos - o[:, None]))


def body_rot(ctx: ObsContext) -> np.ndarray:
    return _flat(rot6d(_local_quat(ctx, ctx.body_quat)))


def body_vel(ctx: ObsContext) -> np.ndarray:
    return _flat(_rotate(ctx.frame()[1], ctx.body_linvel))


def body_angvel(ctx: ObsContext) -> np.ndarray:
    return _flat(_rotate(ctx.frame()[1], ctx.body_angvel))


def contact(ctx: ObsContext) -> np.ndarray:
    return ctx.contact.astype(np.float64)


def object_state(ctx: ObsContext) -> np.ndarray:
    o, inv = ctx.frame()
    n = len(o)
    pos = _rotate(inv, (ctx.object_pos - o)[:, None])[:, 0]
    rot = rot6d(quat_mul(inv, np.broadcast_to(ctx.object_quat, (n, 4))))
    vel = _rotate(inv, np.broadcast_to(ctx.object_linvel, (n, 1, 3)))[:, 0]
    ang = _rotate(inv, np.broadcast_to(ctx.object_angvel, (n, 1, 3)))[:, 0]
    return np.concatenate([pos, rot, vel, ang], axis=1)


def interaction_graph(ctx: ObsContext) -> np.ndarray:
    return _flat(encode_ig(_rotate(ctx.frame()[1], ctx.ig)))


def ref_body_pos(ctx: ObsContext) -> np.ndarray:
    """Next reference body positions relative to the current simulated root."""
    o, inv = ctx.frame()
    return _flat(_rotate(inv, ctx.next_body_pos - o[:, None]))


def ref_body_rot(ctx: ObsContext) -> np.ndarray:
    """Rotation from each simulated body to its next reference orientation."""
    return _flat(rot6d(quat_mul(ctx.next_body_quat, quat_conj(ctx.body_quat))))


def ref_object(ctx: ObsContext) -> np.ndarray:
    o, inv = ctx.frame()
    n = len(o)
    pos = _rotate(inv, (ctx.next_object_pos - o)[:, None])[:, 0]
    rot = rot6d(quat_mul(np.broadcast_to(ctx.next_object_quat, (n, 4)),
                         quat_conj(np.broadcast_to(ctx.object_quat, (n, 4)))))
    return np.concatenate([pos, rot], axis=1)


def ref_ig(ctx: ObsContext) -> np.ndarray:
    return _flat(encode_ig(_rotate(ctx.frame()[1], ctx.next_ig)))


def dev_body_pos(ctx: ObsContext) -> np.ndarray:
    return _flat(_rotate(ctx.frame()[1], ctx.body_pos - ctx.ref_body_pos))


def dev_object(ctx: ObsContext) -> np.ndarray:
    n = ctx.body_pos.shape[0]
    d = np.broadcast_to(ctx.object_pos - ctx.ref_object_pos, (n, 1, 3))
    return _rotate(ctx.frame()[1], d)[:, 0]


def dev_ig(ctx: ObsContext) -> np.ndarray:
    return _flat(_rotate(ctx.frame()[1], ctx.ig - ctx.ref_ig))


def trajectory(ctx: ObsContext) -> np.ndarray:
    """The next T target object positions relative to each agent (trajectory task)."""
    o, inv = ctx.frame()
    return _flat(_rotate(inv, ctx.traj[None] - o[:, None]))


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
