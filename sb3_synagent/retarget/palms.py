"""Lay the closed hands on the object after solving (the 22-body humanoid).

Without fingers the wrist is a leaf: its three hinges move no joint, so nothing in the solve
decides them and they stay where the source's were. The agent's closed hand is a box longer
than a fingered palm, and on the synthetic pair carries it pierced the box being carried by up
to 11 cm; simulated, that overlap throws the object out of the hands in the first steps.

:func:`place_palms` sets each wrist's hinges frame by frame (a grid over their ranges, refined
twice) to the angles of least cost:

- the deepest overlap of the hand box and the object (1 cm costs 1): points of the hand
  inside the object, or points of the object's edges inside the hand;
- for a hand the source labels as touching, within a hand's reach of the surface: the mean
  distance of the palm's points from a plane ``grip_depth`` inside the surface (1 cm costs
  0.1), that much overlap being free: the palm laid on the object, pressing into it;
- the turn away from the solved angles and from the previous frame's (0.1 and 0.05 a radian).

Joint positions, and so every figure measured on them (mesh energy, contacts, foot skate), are
unchanged.
"""

from __future__ import annotations

import itertools

import numpy as np

from sb3_synagent.body.geoms import hand_box, hand_box_points, mirror_hand
from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.skeleton import HAND_BODIES, joint_range_deg
from sb3_synagent.common.rotations import euler_xyz_to_matrix
from sb3_synagent.objects.asset import ObjectAsset

DEPTH_COST = 100.0  # per metre of the deepest point inside the object
FLUSH_COST = 10.0  # per metre of the palm's mean distance from the surface (touching hands)
SOLVED_COST = 0.1  # per radian from the solved angles
PREVIOUS_COST = 0.05  # per radian from the previous frame's choice
COARSE = 9  # grid points per hinge
GRIP_DEPTH = 0.02  # m: a touching palm is laid this far inside the surface (the PD squeezes)


def signed_distance(local: np.ndarray, planes: list[np.ndarray]) -> np.ndarray:
    """Signed distance (negative inside) of object-frame points ``(..., 3)`` to the union of
    convex parts given as face planes ``(F, 4)`` (``n . x + d``, outward ``n``): each part's
    largest face value (exact inside and over a face; a lower bound off an edge), the least
    over the parts."""
    per_part = [(local @ eq[:, :3].T + eq[:, 3]).max(axis=-1) for eq in planes]
    return np.min(per_part, axis=0)


def edge_points(asset: ObjectAsset, spacing: float = 0.01) -> np.ndarray:
    """Points every ``spacing`` metres along the sharp edges (faces meeting at over 5 degrees)
    of the object's convex parts, ``(E, 3)`` in its frame: where an object's edge crosses a
    palm, no point of the hand is inside the object, but these are inside the hand."""
    out = []
    for part in asset.parts:
        hull = part.mesh().convex_hull
        sharp = hull.face_adjacency_edges[hull.face_adjacency_angles > np.deg2rad(5.0)]
        for a, b in hull.vertices[sharp]:
            n = int(np.ceil(np.linalg.norm(b - a) / spacing)) + 1
            out.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    return np.concatenate(out) if out else np.zeros((0, 3))


def place_palms(
    skel: Skeleton,
    root_pos: np.ndarray,
    root_quat: np.ndarray,
    angles: np.ndarray,
    touching: np.ndarray,
    object_pos: np.ndarray,
    object_rot: np.ndarray,
    planes: list[np.ndarray],
    edges: np.ndarray,
    grip_depth: float = GRIP_DEPTH,
) -> np.ndarray:
    """``angles`` ``(T, B-1, 3)`` with the hinges of each leaf wrist re-chosen per frame.

    :param touching: ``(T, 2)`` the source's labels of (left, right) hand touching the object
    :param object_pos: ``(T, 3)``; ``object_rot``: ``(T, 3, 3)`` object-to-world
    :param planes: the object's convex parts as face planes in its frame; ``edges``: points
        on its edges (:func:`edge_points`), in its frame
    :param grip_depth: metres inside the surface a touching palm is laid: a reference never
        says how hard a hand presses, and a palm on the surface under PD control holds a
        carried box with no normal force, so it slides out; a few centimetres of overlap make
        the controller squeeze
    """
    out = angles.copy()
    pos, rot = skel.forward_angles(root_pos, root_quat, angles)
    base, palm = hand_box_points(skel.shape)
    half, centre = hand_box(skel.shape)
    for h, hand in enumerate(HAND_BODIES):
        if hand not in skel.names or _children(skel, hand):
            continue  # a wrist with fingers: the solve places it
        k = skel.names.index(hand)
        points = mirror_hand(base, hand[0])
        mid = mirror_hand(centre[None], hand[0])[0]
        reach = np.linalg.norm(np.abs(centre) + half) + 0.01
        lo, hi = np.deg2rad(joint_range_deg(hand)).T
        grid = np.array(list(itertools.product(*np.linspace(lo, hi, COARSE).T)))
        prev = angles[0, k - 1]
        for t in range(len(angles)):
            solved = angles[t, k - 1]
            world_edges = object_pos[t] + edges @ object_rot[t].T
            near = world_edges[np.linalg.norm(world_edges - pos[t, k], axis=1) < reach]
            wrist = (pos[t, k] - object_pos[t]) @ object_rot[t]
            lay = touching[t, h] and signed_distance(wrist[None], planes)[0] < reach

            def cost(cand: np.ndarray, t: int = t, solved: np.ndarray = solved, prev=prev, lay=lay):
                world = np.einsum("ij,gjk->gik", rot[t, skel.parents[k]], euler_xyz_to_matrix(cand))
                pts = pos[t, k] + np.einsum("gij,pj->gpi", world, points)
                sd = signed_distance((pts - object_pos[t]) @ object_rot[t], planes)
                depth = np.maximum(-sd, 0.0).max(axis=1)
                if len(near):  # the object's edges inside the hand box
                    rel = np.einsum("gji,ej->gei", world, near - pos[t, k]) - mid
                    inside = (half - np.abs(rel)).min(axis=2)
                    depth = np.maximum(depth, inside.max(axis=1))
                if lay:  # labelled touching, and within a hand's reach of the surface
                    c = DEPTH_COST * np.maximum(depth - grip_depth, 0.0)
                    c = c + FLUSH_COST * np.abs(sd[:, palm] + grip_depth).mean(axis=1)
                else:
                    c = DEPTH_COST * depth
                c = c + SOLVED_COST * np.linalg.norm(cand - solved, axis=1)
                return c + PREVIOUS_COST * np.linalg.norm(cand - prev, axis=1)

            cand = np.vstack([grid, solved, prev])
            best = cand[np.argmin(cost(cand))]
            step = (hi - lo) / (COARSE - 1)
            for _ in range(2):  # refine: a 5 x 5 x 5 grid of half the spacing around the best
                offsets = np.array(list(itertools.product(*[np.linspace(-1, 1, 5)] * 3)))
                cand = np.clip(best + offsets * step / 2, lo, hi)
                best = cand[np.argmin(cost(cand))]
                step = step / 2
            out[t, k - 1] = prev = best
    return out


def _children(skel: Skeleton, body: str) -> list[int]:
    k = skel.names.index(body)
    return [i for i, p in enumerate(skel.parents) if p == k]
