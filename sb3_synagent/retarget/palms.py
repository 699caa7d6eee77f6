"""Lay the closed hands on the object after solving (the 22-body humanoid).

Without fingers the wrist is a leaf: its three hinges move no joint, so nothing in the solve
decides them and they stay where the source's were. The agent's closed hand is a box longer
than a fingered palm, and on the synthetic pair carries it pierced the box being carried by up
to 11 cm; simulated, that overlap throws the object out of the hands in the first steps.

:func:`place_palms` sets each wrist's hinges frame by frame (a grid over their ranges, refined
twice) to the angles of least cost:

- the hand box's depth in the object (1 cm costs 1): how far it must move to leave it, by
  the separating axes of two convex solids, the depth the simulator's contact will have (a
  hand straddling the object's edge is deeper than any one point of either shows);
- for a hand the source labels as touching, within a hand's reach of the surface: the mean
  distance of the palm's points from a plane ``grip_depth`` inside the surface (1 cm costs
  0.1), that much overlap being free: the palm laid on the object, pressing into it;
- the turn away from the solved angles and from the previous frame's (0.1 and 0.5 a radian:
  smooth wrists, at most a few degrees a frame but where a hand meets or leaves the object).

Joint positions, and so every figure measured on them (mesh energy, contacts, foot skate), are
unchanged.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from sb3_synagent.body.geoms import hand_box, hand_box_points, mirror_hand
from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.skeleton import HAND_BODIES, joint_range_deg
from sb3_synagent.common.rotations import euler_xyz_to_matrix
from sb3_synagent.objects.asset import ObjectAsset

DEPTH_COST = 100.0  # per metre of the deepest point inside the object
FLUSH_COST = 10.0  # per metre of the palm's mean distance from the surface (touching hands)
SOLVED_COST = 0.1  # per radian from the solved angles
PREVIOUS_COST = 0.5  # per radian from the previous frame's choice (10 degrees: 0.09, a 1 cm gap)
COARSE = 9  # grid points per hinge
GRIP_DEPTH = 0.02  # m: a touching palm is laid this far inside the surface (the PD squeezes)


def signed_distance(local: np.ndarray, planes: list[np.ndarray]) -> np.ndarray:
    """Signed distance (negative inside) of object-frame points ``(..., 3)`` to the union of
    convex parts given as face planes ``(F, 4)`` (``n . x + d``, outward ``n``): each part's
    largest face value (exact inside and over a face; a lower bound off an edge), the least
    over the parts."""
    per_part = [(local @ eq[:, :3].T + eq[:, 3]).max(axis=-1) for eq in planes]
    return np.min(per_part, axis=0)


def nearby_planes(planes: list[np.ndarray], centre: np.ndarray, radius: float) -> list:
    """The faces of ``planes`` that can decide :func:`signed_distance` anywhere within
    ``radius`` of ``centre`` (object frame): signed distances change by at most the distance
    moved (unit normals), so a face more than ``2 radius`` below its part's largest value at
    the centre never is the largest there, and a part whose least possible value exceeds
    another's greatest never is the least. Exact; a scanned mesh's thousands of faces become
    the few near a hand."""
    values = [eq[:, :3] @ centre + eq[:, 3] for eq in planes]
    tops = np.array([v.max() for v in values])
    keep = tops - radius <= (tops + radius).min()
    return [eq[v >= v.max() - 2 * radius] for eq, v, k in zip(planes, values, keep) if k]


SHARP_DEG = 20.0  # hull edges whose faces meet at more than this are tested edge on edge
MERGE_DEG = 5.0  # sharp-edge directions closer than this are tested as one


@dataclass(frozen=True)
class Solid:
    """One convex part of an object, as the separating-axis test reads it (object frame):
    its hull's ``vertices`` ``(V, 3)``, its distinct face ``normals`` ``(N, 3)`` with the
    part's ``extent`` ``(N, 2)`` (least and greatest of ``vertices @ n``), the distinct
    directions of its sharp edges ``(S, 3)``, and a bounding sphere."""

    vertices: np.ndarray
    normals: np.ndarray
    extent: np.ndarray
    edges: np.ndarray
    centre: np.ndarray
    radius: float


def _distinct(directions: np.ndarray, degrees: float) -> np.ndarray:
    """Unit ``directions`` with those within ``degrees`` of one kept (either sign) left out."""
    kept: list[np.ndarray] = []
    cos = np.cos(np.deg2rad(degrees))
    for u in directions / np.linalg.norm(directions, axis=1, keepdims=True):
        if not kept or np.abs(np.array(kept) @ u).max() < cos:
            kept.append(u)
    return np.array(kept).reshape(-1, 3)


def convex_solids(asset: ObjectAsset) -> list[Solid]:
    """The object's convex parts for :func:`solid_overlap` (made once per object)."""
    out = []
    for part in asset.parts:
        hull = part.mesh().convex_hull
        v = np.asarray(hull.vertices, float)
        normals = _distinct(np.asarray(hull.face_normals, float), 1e-3)
        proj = v @ normals.T
        sharp = hull.face_adjacency_edges[hull.face_adjacency_angles > np.deg2rad(SHARP_DEG)]
        edges = _distinct(v[sharp[:, 1]] - v[sharp[:, 0]], MERGE_DEG) if len(sharp) else v[:0]
        centre = v.mean(axis=0)
        radius = float(np.linalg.norm(v - centre, axis=1).max())
        extent = np.stack([proj.min(0), proj.max(0)], 1)
        out.append(Solid(v, normals, extent, edges, centre, radius))
    return out


def solid_overlap(centre: np.ndarray, axes: np.ndarray, half: np.ndarray, solid: Solid):
    """How far ``G`` boxes (``centre`` ``(G, 3)``, ``axes`` ``(G, 3, 3)`` whose rows are the
    box's axes, ``half`` sizes ``(3,)``, object frame) must move to leave ``solid``: the least
    overlap of their projections over the separating axes (the solid's face normals, the box's
    axes, their cross products with the solid's sharp edges), 0 where one separates them. The
    depth a simulator's box-on-convex contact reports (MuJoCo's: checked in the tests); exact
    where every hull edge is sharp (a box), else never less than the true depth."""
    n = solid.normals
    rad = np.einsum("i,gin->gn", half, np.abs(axes @ n.T))
    c = centre @ n.T
    lo, hi = solid.extent[:, 0], solid.extent[:, 1]
    best = np.minimum(hi - (c - rad), (c + rad) - lo).min(axis=1)
    cross = np.cross(axes[:, :, None, :], solid.edges[None, None]).reshape(len(axes), -1, 3)
    length = np.linalg.norm(cross, axis=2, keepdims=True)
    u = np.concatenate([axes, cross / np.maximum(length, 1e-9)], axis=1)  # (G, K, 3)
    proj = u @ solid.vertices.T
    c = np.einsum("gkj,gj->gk", u, centre)
    rad = np.einsum("i,gki->gk", half, np.abs(u @ np.swapaxes(axes, 1, 2)))
    ov = np.minimum(proj.max(2) - (c - rad), (c + rad) - proj.min(2))
    degenerate = np.concatenate([np.zeros((len(axes), 3), bool), length[..., 0] < 1e-6], 1)
    return np.maximum(np.minimum(best, np.where(degenerate, np.inf, ov).min(axis=1)), 0.0)


class HandBox:
    """One closed hand's box (left or right) and what overlaps it: the object's points inside
    it, its points inside the object.

    :param side: ``L`` or ``R``; ``shape``: the agent's shape vector
    """

    def __init__(self, side: str, shape: np.ndarray | None):
        base, self.palm = hand_box_points(shape)
        half, centre = hand_box(shape)
        self.points = mirror_hand(base, side)
        self.half, self.mid = half, mirror_hand(centre[None], side)[0]
        self.reach = float(np.linalg.norm(np.abs(centre) + half)) + 0.01  # wrist to any point

    def overlap(
        self,
        world: np.ndarray,
        wrist: np.ndarray,
        object_pos: np.ndarray,
        object_rot: np.ndarray,
        planes: list[np.ndarray],
        solids: list[Solid],
    ) -> tuple[np.ndarray, np.ndarray]:
        """For ``G`` wrist rotations ``world`` ``(G, 3, 3)`` (hand-to-world) at wrist position
        ``wrist``: the hand box's depth in the object ``(G,)`` (metres: the deepest of its
        convex parts, :func:`solid_overlap`) and every hand point's signed distance ``(G, P)``.
        ``solids``: :func:`convex_solids`, in the object's frame."""
        pts = wrist + np.swapaxes(world @ self.points.T, 1, 2)
        sd = signed_distance((pts - object_pos) @ object_rot, planes)
        centre = (wrist + world @ self.mid - object_pos) @ object_rot
        axes = np.swapaxes(object_rot.T @ world, 1, 2)  # rows: the hand's axes, object frame
        local = (wrist - object_pos) @ object_rot
        depth = np.zeros(len(world))
        for solid in solids:  # those the hand can reach from its wrist
            if np.linalg.norm(local - solid.centre) < solid.radius + self.reach:
                depth = np.maximum(depth, solid_overlap(centre, axes, self.half, solid))
        return depth, sd


def leaf_wrists(skel_names, parents) -> list[tuple[int, str]]:
    """``(index, name)`` of the wrists without fingers below them (the closed hands)."""
    return [
        (h, hand)
        for h, hand in enumerate(HAND_BODIES)
        if hand in skel_names and skel_names.index(hand) not in set(parents)
    ]


def hand_overlap(
    body_names,
    parents,
    body_pos: np.ndarray,
    body_rot: np.ndarray,
    shape: np.ndarray | None,
    object_pos: np.ndarray,
    object_rot: np.ndarray,
    planes: list[np.ndarray],
    solids: list[Solid],
) -> np.ndarray:
    """``(T, 2)`` the deepest overlap of each closed hand (left, right) with the object per
    frame, metres (0 where a hand has fingers or is absent); ``body_rot`` ``(T, B, 3, 3)``."""
    out = np.zeros((len(body_pos), 2))
    for h, hand in leaf_wrists(list(body_names), list(parents)):
        k = list(body_names).index(hand)
        box = HandBox(hand[0], shape)
        for t in range(len(body_pos)):
            wrist = (body_pos[t, k] - object_pos[t]) @ object_rot[t]
            near = nearby_planes(planes, wrist, box.reach)
            out[t, h] = box.overlap(
                body_rot[t, k][None], body_pos[t, k], object_pos[t], object_rot[t], near, solids
            )[0][0]
    return out


def place_palms(
    skel: Skeleton,
    root_pos: np.ndarray,
    root_quat: np.ndarray,
    angles: np.ndarray,
    touching: np.ndarray,
    object_pos: np.ndarray,
    object_rot: np.ndarray,
    planes: list[np.ndarray],
    solids: list[Solid],
    grip_depth: float = GRIP_DEPTH,
) -> np.ndarray:
    """``angles`` ``(T, B-1, 3)`` with the hinges of each leaf wrist re-chosen per frame.

    :param touching: ``(T, 2)`` the source's labels of (left, right) hand touching the object
    :param object_pos: ``(T, 3)``; ``object_rot``: ``(T, 3, 3)`` object-to-world
    :param planes: the object's convex parts as face planes in its frame; ``solids``: the
        same parts for the depth test (:func:`convex_solids`)
    :param grip_depth: metres inside the surface a touching palm is laid: a reference never
        says how hard a hand presses, and a palm on the surface under PD control holds a
        carried box with no normal force, so it slides out; a few centimetres of overlap make
        the controller squeeze
    """
    out = angles.copy()
    pos, rot = skel.forward_angles(root_pos, root_quat, angles)
    refine = np.array(list(itertools.product(*[np.linspace(-1, 1, 5)] * 3)))
    for h, hand in leaf_wrists(skel.names, skel.parents):
        k = skel.names.index(hand)
        box = HandBox(hand[0], skel.shape)
        lo, hi = np.deg2rad(joint_range_deg(hand)).T
        grid = np.array(list(itertools.product(*np.linspace(lo, hi, COARSE).T)))
        prev: np.ndarray | None = None  # the first frame has none
        for t in range(len(angles)):
            solved = angles[t, k - 1]
            wrist = (pos[t, k] - object_pos[t]) @ object_rot[t]
            near = nearby_planes(planes, wrist, box.reach)  # exact within reach (the wrist too)
            if signed_distance(wrist[None], near)[0] > box.reach:  # the hand cannot meet it
                out[t, k - 1] = prev = solved
                continue
            lay = bool(touching[t, h])

            def cost(cand: np.ndarray, t: int = t, solved: np.ndarray = solved, prev=prev, lay=lay):
                world = rot[t, skel.parents[k]] @ euler_xyz_to_matrix(cand)
                at = (pos[t, k], object_pos[t], object_rot[t])
                depth, sd = box.overlap(world, *at, near, solids)
                if lay:  # labelled touching, and within a hand's reach of the surface
                    c = DEPTH_COST * np.maximum(depth - grip_depth, 0.0)
                    c = c + FLUSH_COST * np.abs(sd[:, box.palm] + grip_depth).mean(axis=1)
                else:
                    c = DEPTH_COST * depth
                c = c + SOLVED_COST * np.linalg.norm(cand - solved, axis=1)
                if prev is None:
                    return c
                return c + PREVIOUS_COST * np.linalg.norm(cand - prev, axis=1)

            # around the previous frame's choice first (motion is smooth); the whole range's
            # grid where that leaves the hand in the object
            step = (hi - lo) / (COARSE - 1)
            centre = solved if prev is None else prev
            cand = np.vstack([np.clip(centre + refine * step, lo, hi), solved])
            costs = cost(cand)
            worst = DEPTH_COST * 0.005 + (FLUSH_COST * 0.05 if lay else 0.0)
            if prev is None or costs.min() > worst:
                cand = np.vstack([grid, cand])
                costs = np.concatenate([cost(grid), costs])
            best = cand[np.argmin(costs)]
            for _ in range(2):  # refine: a 5 x 5 x 5 grid of half the spacing around the best
                cand = np.clip(best + refine * step / 2, lo, hi)
                best = cand[np.argmin(cost(cand))]
                step = step / 2
            out[t, k - 1] = prev = best
    return out
