"""Ternary contact labels and body-to-surface distances.

Labels follow the paper: a body closer than ``near`` (0.07 m) to the object's surface must touch
(+1), one farther than ``far`` (0.2 m) must not (-1), in between is "don't care" (0).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from sb3_synagent.common.rotations import quat_conj, quat_rotate

CONTACT_NEAR = 0.07
CONTACT_FAR = 0.2


def surface_distances(
    body_pos: np.ndarray,
    object_pos: np.ndarray,
    object_quat: np.ndarray,
    surface_points: np.ndarray,
    tree: cKDTree | None = None,
) -> np.ndarray:
    """Distance from each body to the nearest object surface point.

    Queried in the object frame with a KD-tree (one tree for the whole clip, not a
    frames x bodies x points broadcast).

    :param body_pos: ``(T, B, 3)`` world positions
    :param object_pos: ``(T, 3)``; ``object_quat``: ``(T, 4)`` ``w x y z``
    :param surface_points: ``(P, 3)`` in the object frame
    :return: ``(T, B)`` metres
    """
    tree = tree or cKDTree(surface_points)
    rel = body_pos - object_pos[:, None, :]
    local = quat_rotate(quat_conj(object_quat)[:, None, :], rel)
    dist, _ = tree.query(local.reshape(-1, 3))
    return dist.reshape(body_pos.shape[:2])


def labels_from_distance(
    dist: np.ndarray, near: float = CONTACT_NEAR, far: float = CONTACT_FAR
) -> np.ndarray:
    """``(T, B)`` int8 labels from distances: +1 below ``near``, -1 above ``far``, else 0."""
    if not near < far:
        raise ValueError(f"contact thresholds need near < far, got {near} and {far}")
    out = np.zeros(dist.shape, dtype=np.int8)
    out[dist < near] = 1
    out[dist > far] = -1
    return out
