"""The goal task (the CooHOI-style baseline): carry the object to a final target, nothing more.

CooHOI (SYNAGENT.md, "Stages II and III") sees the object as the 8 corners of its bounding box,
a *held point* where the hands go and a *standing point* on the floor in front of it, and the
target as the box's 8 corners placed there; it is paid hand-shaped rewards for walking to the
standing point, putting the hands on the held point, carrying the object toward the target and
setting it down there. Rebuilt here on our simulator for any object:

- the bounding box is the object's surface points' (object frame);
- each agent's held point is the centre of one of the box's four side faces (at the box's
  mid-height), chosen when the episode starts: the face nearest to the agent's root, each agent
  taking a face no earlier agent took (two agents on the same side are sent to opposite faces);
  the standing point is that face centre ``stand_offset`` metres out along the face's normal,
  on the floor; both move with the object;
- the target is the object path's last point (the goal task observes no other), the target box
  the bounding box there in the object's current orientation.

The reward has CooHOI's eight terms and weights (:class:`GoalReward`), without its AMP style
term (no motion prior is built here).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from sb3_synagent.common.schema import NonNegativeFloat, PositiveFloat
from sb3_synagent.envs.terms.obs_kernels import heading

#: the goal observation's points per agent: 8 box corners, 8 target corners, held, standing
N_GOAL_POINTS = 18
#: the reward's terms, in the order of :func:`goal_reward`'s table
GOAL_TERMS = (
    "walk_pos",
    "walk_vel",
    "walk_face",
    "hands",
    "carry_far",
    "carry_near",
    "carry_dir",
    "put_down",
)


@dataclass(frozen=True)
class GoalReward:
    """The goal task's reward: CooHOI's task weights (they sum to 1.2, as CooHOI's do) and
    the distances and speeds its terms read.

    :param walk_pos: weight of ``exp(-0.5 d^2)``, d = root to standing point (ground plane, m)
    :param walk_vel: weight of ``exp(-2 max(0, walk_speed - v . u)^2)``, the root's velocity
        toward the standing point
    :param walk_face: weight of ``max(0, facing . u)``, facing the object
    :param hands: weight of ``exp(-5 d^2)``, d = the hands' midpoint to the held point (3-D)
    :param carry_far: weight of ``exp(-2 max(0, carry_speed - v . u)^2)``, the object's
        velocity toward the target (ground plane), while the object is lifted
    :param carry_near: weight of ``exp(-10 d^2)``, d = object to target (ground plane), while
        lifted
    :param carry_dir: weight of ``max(0, facing . u)``, the agent facing the target, while lifted
    :param put_down: weight of ``exp(-10 dz^2)``, the object's height against the target's,
        once within ``near`` of it on the ground plane
    :param walk_speed: m/s toward the standing point; ``carry_speed``: m/s toward the target
    :param arrived: metres from the standing point within which the three walk terms pay 1
        (as they do whenever the object is lifted)
    :param near: metres (ground plane) within which the object is at the target: ``carry_far``
        pays 1 and ``put_down`` starts
    :param lifted: metres above the floor of the box's lowest corner that count as lifted
    :param stand_offset: metres from a held face's centre out to the standing point
    """

    walk_pos: NonNegativeFloat = 0.1
    walk_vel: NonNegativeFloat = 0.1
    walk_face: NonNegativeFloat = 0.1
    hands: NonNegativeFloat = 0.4
    carry_far: NonNegativeFloat = 0.1
    carry_near: NonNegativeFloat = 0.2
    carry_dir: NonNegativeFloat = 0.1
    put_down: NonNegativeFloat = 0.1
    walk_speed: PositiveFloat = 1.0
    carry_speed: PositiveFloat = 0.5
    arrived: PositiveFloat = 0.5
    near: PositiveFloat = 0.3
    lifted: NonNegativeFloat = 0.05
    stand_offset: NonNegativeFloat = 0.35

    def weights(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in GOAL_TERMS])


def box_corners(points: np.ndarray) -> np.ndarray:
    """``(8, 3)`` corners of the axis-aligned bounding box of ``points`` ``(P, 3)``."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    return np.array(list(itertools.product(*zip(lo, hi))))


def side_faces(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``(4, 3)`` (at mid-height) and outward normals ``(4, 3)`` of the box's faces
    +x, -x, +y, -y (object frame)."""
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    mid = 0.5 * (lo + hi)
    centres = np.array(
        [
            [hi[0], mid[1], mid[2]],
            [lo[0], mid[1], mid[2]],
            [mid[0], hi[1], mid[2]],
            [mid[0], lo[1], mid[2]],
        ]
    )
    normals = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]])
    return centres, normals


def assign_faces(
    corners: np.ndarray, object_pos: np.ndarray, object_mat: np.ndarray, roots: np.ndarray
) -> np.ndarray:
    """Each agent's face (an index of :func:`side_faces`): the nearest to its root ``(N, 3)``
    on the ground plane, each agent in turn taking one no earlier agent took (repeats only
    with more than four agents)."""
    centres, _ = side_faces(corners)
    world = object_pos + centres @ object_mat.T
    taken: list[int] = []
    out = []
    for root in roots:
        d = np.linalg.norm(world[:, :2] - root[:2], axis=1)
        order = [int(f) for f in np.argsort(d, kind="stable")]
        free = [f for f in order if f not in taken] or order
        taken.append(free[0])
        out.append(free[0])
    return np.array(out, int)


@dataclass(frozen=True)
class GoalFrame:
    """World points of the goal task at one state: ``held`` and ``standing`` ``(N, 3)``,
    ``corners`` and ``target_corners`` ``(8, 3)``."""

    held: np.ndarray
    standing: np.ndarray
    corners: np.ndarray
    target_corners: np.ndarray

    def points(self) -> np.ndarray:
        """``(N, 18, 3)``: corners, target corners, held point, standing point per agent."""
        n = len(self.held)
        shared = np.concatenate([self.corners, self.target_corners])
        return np.concatenate(
            [np.broadcast_to(shared, (n, 16, 3)), self.held[:, None], self.standing[:, None]], 1
        )


def goal_frame(
    corners: np.ndarray,
    faces: np.ndarray,
    object_pos: np.ndarray,
    object_mat: np.ndarray,
    target: np.ndarray,
    stand_offset: float,
) -> GoalFrame:
    """The goal task's world points for box ``corners`` (object frame), the agents' ``faces``,
    the object's pose and the ``target`` position ``(3,)``."""
    centres, normals = side_faces(corners)
    held = object_pos + centres[faces] @ object_mat.T
    out = normals[faces] @ object_mat.T
    out[:, 2] = 0.0
    out /= np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-9)
    standing = held + stand_offset * out
    standing[:, 2] = 0.0
    world = corners @ object_mat.T
    return GoalFrame(held, standing, object_pos + world, target + world)


def _unit2(v: np.ndarray) -> np.ndarray:
    """Ground-plane unit vectors of ``v`` ``(..., 3)`` (zero stays zero)."""
    flat = v[..., :2]
    return flat / np.maximum(np.linalg.norm(flat, axis=-1, keepdims=True), 1e-9)


def goal_reward(
    w: GoalReward,
    frame: GoalFrame,
    root_pos: np.ndarray,
    root_vel: np.ndarray,
    facing: np.ndarray,
    hands: np.ndarray,
    object_pos: np.ndarray,
    object_vel: np.ndarray,
    target: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Rewards ``(N,)`` and the table of the eight terms ``(N, 8)`` (order: :data:`GOAL_TERMS`)
    of agents with roots ``root_pos`` / ``root_vel`` ``(N, 3)``, ground-plane ``facing`` unit
    vectors ``(N, 2)`` and ``hands`` ``(N, H, 3)``."""
    n = len(root_pos)
    lifted = float(frame.corners[:, 2].min() > w.lifted)
    to_stand = frame.standing[:, :2] - root_pos[:, :2]
    d_stand = np.linalg.norm(to_stand, axis=1)
    u_stand = _unit2(np.concatenate([to_stand, np.zeros((n, 1))], 1))
    walk_pos = np.exp(-0.5 * d_stand**2)
    walk_vel = np.exp(
        -2.0 * np.maximum(0.0, w.walk_speed - (root_vel[:, :2] * u_stand).sum(1)) ** 2
    )
    walk_face = np.maximum(0.0, (facing * _unit2(object_pos - root_pos)).sum(1))
    done = (d_stand < w.arrived) | bool(lifted)
    walk = np.where(done[:, None], 1.0, np.stack([walk_pos, walk_vel, walk_face], 1))
    hand_d = np.linalg.norm(hands.mean(axis=1) - frame.held, axis=1)
    hand = np.exp(-5.0 * hand_d**2)
    to_goal = target - object_pos
    d_goal = float(np.linalg.norm(to_goal[:2]))
    u_goal = _unit2(to_goal)
    near = d_goal < w.near
    far = (
        1.0
        if near
        else float(np.exp(-2.0 * max(0.0, w.carry_speed - float(object_vel[:2] @ u_goal)) ** 2))
    )
    carry_near = float(np.exp(-10.0 * d_goal**2))
    carry_dir = np.maximum(0.0, facing @ u_goal)
    put = float(np.exp(-10.0 * (object_pos[2] - target[2]) ** 2)) if near else 0.0
    table = np.column_stack(
        [
            walk,
            hand,
            np.full(n, lifted * far),
            np.full(n, lifted * carry_near),
            lifted * carry_dir,
            np.full(n, lifted * put),
        ]
    )
    return table @ w.weights(), table


class GoalTask:
    """One scene's goal-task state: the box of the current object and the agents' faces,
    fixed at an episode's first state (after :meth:`reset`), and the world points and rewards
    of each state (a :class:`~sb3_synagent.envs.sim_state.SimState`)."""

    def __init__(self, weights: GoalReward):
        self.weights = weights
        self.corners: np.ndarray | None = None
        self.faces: np.ndarray | None = None
        self.frame: GoalFrame | None = None

    def reset(self) -> None:
        self.corners = self.faces = self.frame = None

    def points(self, surface_points: np.ndarray, state, target: np.ndarray) -> np.ndarray:
        """``(N, 18, 3)`` of :meth:`GoalFrame.points` for ``state`` and the ``target``
        position; the first call after :meth:`reset` chooses the agents' faces."""
        if self.faces is None:
            self.corners = box_corners(surface_points)
            self.faces = assign_faces(
                self.corners, state.object_pos, state.object_mat, state.body_pos[:, 0]
            )
        assert self.corners is not None
        self.frame = goal_frame(
            self.corners,
            self.faces,
            state.object_pos,
            state.object_mat,
            target,
            self.weights.stand_offset,
        )
        return self.frame.points()

    def rewards(self, state, hands: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, list]:
        """Rewards ``(N,)`` and per-agent info dicts (``reward/<term>``, ``dev/goal_dist``) of
        ``state``, its points computed (:meth:`points`); ``hands``: the hand bodies' indices."""
        assert self.frame is not None, "points() first: the rewards read this state's points"
        _, c, s = heading(state.body_pos[:, 0], state.body_quat[:, 0])
        total, table = goal_reward(
            self.weights,
            self.frame,
            state.body_pos[:, 0],
            state.body_linvel[:, 0],
            np.stack([c, s], 1),
            state.body_pos[:, hands],
            state.object_pos,
            state.object_linvel,
            target,
        )
        dist = float(np.linalg.norm(state.object_pos[:2] - target[:2]))
        keys = [f"reward/{k}" for k in GOAL_TERMS]
        infos = [{**dict(zip(keys, row)), "dev/goal_dist": dist} for row in table.tolist()]
        return total, infos
