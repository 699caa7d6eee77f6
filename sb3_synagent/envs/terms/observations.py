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
from sb3_synagent.envs.terms import kernels as k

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

    The terms run compiled loops (:mod:`~sb3_synagent.envs.terms.kernels`).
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
    _frame: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    _mats: dict[str, np.ndarray] | None = None

    def frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(origin (N, 3), cos (N,), sin (N,))`` of each agent's heading, computed once."""
        if self._frame is None:
            self._frame = k.heading(self.body_pos[:, 0], self.body_quat[:, 0])
        return self._frame

    def mat(self, name: str) -> np.ndarray:
        """Rotation matrices of ``body`` / ``object`` / ``next_body`` / ``next_object``: the
        given ones, or computed from the quaternions once."""
        given = getattr(self, f"{name}_mat")
        if given is not None:
            return given
        self._mats = self._mats or {}
        if name not in self._mats:
            self._mats[name] = quat_to_matrix(getattr(self, f"{name}_quat"), unit=True)
        return self._mats[name]


def body_pos(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` body positions relative to the agent's root on the ground."""
    o, c, s = ctx.frame()
    return k.local_vectors(ctx.body_pos, o, c, s)


def body_rot(ctx: ObsContext) -> np.ndarray:
    """``(N, 6B)`` body orientations (first two matrix columns)."""
    _, c, s = ctx.frame()
    return k.local_rot6d(ctx.mat("body"), c, s)


def body_vel(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` body linear velocities."""
    _, c, s = ctx.frame()
    return k.local_free(ctx.body_linvel, c, s)


def body_angvel(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` body angular velocities."""
    _, c, s = ctx.frame()
    return k.local_free(ctx.body_angvel, c, s)


def contact(ctx: ObsContext) -> np.ndarray:
    """``(N, B)`` 0/1 contact with the object."""
    return ctx.contact.astype(np.float64)


def object_state(ctx: ObsContext) -> np.ndarray:
    """``(N, 15)`` object position, orientation (6), linear and angular velocity."""
    o, c, s = ctx.frame()
    return k.object_block(ctx.object_pos, ctx.mat("object"), ctx.object_linvel,
                          ctx.object_angvel, o, c, s)


def interaction_graph(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` encoded vectors from each body to the nearest object surface point."""
    _, c, s = ctx.frame()
    return k.local_ig(ctx.ig, c, s, IG_DECAY)


def ref_body_pos(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` next reference body positions relative to the current simulated root."""
    o, c, s = ctx.frame()
    return k.local_vectors(ctx.next_body_pos, o, c, s)


def ref_body_rot(ctx: ObsContext) -> np.ndarray:
    """``(N, 6B)`` rotation from each simulated body to its next reference orientation."""
    _, c, s = ctx.frame()
    return k.relative_rot6d(ctx.mat("next_body"), ctx.mat("body"), c, s)


def ref_object(ctx: ObsContext) -> np.ndarray:
    """``(N, 9)`` next reference object position, and the rotation to it from the current."""
    o, c, s = ctx.frame()
    return k.ref_object_block(ctx.next_object_pos, ctx.mat("next_object"), ctx.mat("object"),
                              o, c, s)


def ref_ig(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` the reference interaction graph one step ahead, encoded."""
    _, c, s = ctx.frame()
    return k.local_ig(ctx.next_ig, c, s, IG_DECAY)


def dev_body_pos(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` simulated minus reference body positions (current step)."""
    _, c, s = ctx.frame()
    return k.local_diff(ctx.body_pos, ctx.ref_body_pos, c, s)


def dev_object(ctx: ObsContext) -> np.ndarray:
    """``(N, 3)`` simulated minus reference object position."""
    _, c, s = ctx.frame()
    return k.free_vector(ctx.object_pos - ctx.ref_object_pos, c, s)


def dev_ig(ctx: ObsContext) -> np.ndarray:
    """``(N, 3B)`` simulated minus reference interaction graph."""
    _, c, s = ctx.frame()
    return k.local_diff(ctx.ig, ctx.ref_ig, c, s)


def trajectory(ctx: ObsContext) -> np.ndarray:
    """``(N, 3T)`` the next T target object positions relative to each agent."""
    o, c, s = ctx.frame()
    return k.local_vectors(np.broadcast_to(ctx.traj, (len(c),) + ctx.traj.shape), o, c, s)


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
