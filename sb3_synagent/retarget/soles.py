"""Keep the agent's toe soles out of the floor after solving.

The solver's floor term keeps every joint above the floor, but a toe is a leaf: its rotation
moves no joint, so nothing in the solve decides it, and a subject who stands lower than the
agent's soles leaves the agent's toe boxes up to 2 cm under the floor. :func:`level_toes`
sets each toe's pitch (its ``y`` hinge, within its range) per frame to the value nearest the
solved one at which the toe box's bottom corners clear the floor (the lowest reachable where
none does). Joint positions, and so every figure measured on them (mesh energy, contacts, foot
skate), are unchanged.
"""

from __future__ import annotations

import numpy as np

from sb3_synagent.body.geoms import sole_corners
from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.skeleton import joint_range_deg
from sb3_synagent.common.rotations import euler_xyz_to_matrix

TOES = ("L_Toe", "R_Toe")
PITCH = 1  # the y hinge: the toe box tilts about the foot's lateral axis
STEPS = 101


def level_toes(
    skel: Skeleton, root_pos: np.ndarray, root_quat: np.ndarray, angles: np.ndarray
) -> np.ndarray:
    """``angles`` ``(T, B-1, 3)`` with each toe's pitch moved, frame by frame, to the nearest
    value (on a grid of its range) whose sole corners are at or above the floor."""
    if not all(t in skel.names for t in TOES):
        return angles
    out = angles.copy()
    pos, rot = skel.forward_angles(root_pos, root_quat, angles)
    corners = sole_corners(skel.shape)
    for toe in TOES:
        k = skel.names.index(toe)
        parent = skel.parents[k]
        lo, hi = np.deg2rad(joint_range_deg(toe)[PITCH])
        grid = np.linspace(lo, hi, STEPS)  # (G,)
        cand = np.repeat(angles[:, None, k - 1], STEPS, axis=1)  # (T, G, 3)
        cand[..., PITCH] = grid
        local = euler_xyz_to_matrix(cand)  # (T, G, 3, 3)
        world = np.einsum("tij,tgjk->tgik", rot[:, parent], local)
        low = (
            pos[:, None, k, 2, None] + np.einsum("tgij,cj->tgci", world, corners[toe])[..., 2]
        ).min(axis=-1)  # (T, G): the lowest corner for each pitch
        current = angles[:, k - 1, PITCH]
        clear = low >= 0.0
        # lexicographic: any clear pitch beats every sinking one; among clear ones the nearest,
        # among sinking ones the shallowest (a radian of pitch weighs a tenth of a millimetre)
        dist = np.abs(grid[None] - current[:, None])
        cost = np.where(clear, dist, 10.0 + 1e4 * -low + dist)
        best = grid[np.argmin(cost, axis=1)]
        now = pos[:, k, None, 2] + np.einsum("tij,cj->tci", rot[:, k], corners[toe])[..., 2]
        sinks = now.min(axis=-1) < 0.0
        out[:, k - 1, PITCH] = np.where(sinks, best, current)
    return out
