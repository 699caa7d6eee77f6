"""Small vectorised tools for kinematic synthesis: frame alignment, two-bone IK, filters.

All functions work on a leading frame axis ``T``.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d, minimum_filter1d

_EPS = 1e-9


def normalize(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), _EPS)


def orthogonal_part(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Component of ``v`` orthogonal to the unit vector ``axis``."""
    return v - np.sum(v * axis, axis=-1, keepdims=True) * axis


def _frame(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    e1 = normalize(a)
    e2 = normalize(orthogonal_part(b, e1))
    e3 = np.cross(e1, e2)
    return np.stack([e1, e2, e3], axis=-1)


def align(rest_primary, rest_secondary, target_primary, target_secondary) -> np.ndarray:
    """Rotation taking ``rest_primary`` onto ``target_primary`` exactly and ``rest_secondary``
    into the half-plane of ``target_secondary`` (all ``(..., 3)``, broadcast)."""
    a = _frame(np.asarray(rest_primary, float), np.asarray(rest_secondary, float))
    b = _frame(np.asarray(target_primary, float), np.asarray(target_secondary, float))
    return b @ np.swapaxes(np.broadcast_to(a, b.shape), -1, -2)


def two_bone(
    root: np.ndarray,
    target: np.ndarray,
    len1: float,
    len2: float,
    pole: np.ndarray,
    max_reach: float = 0.999,
) -> tuple[np.ndarray, np.ndarray]:
    """Middle-joint position of a two-segment chain from ``root`` to ``target``.

    The chain bends towards ``pole``. A target beyond ``max_reach * (len1 + len2)`` is pulled in
    along the root-target line.

    :return: the middle joint ``(T, 3)`` and the end actually reached ``(T, 3)``
    """
    d = target - root
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    dn = d / np.maximum(dist, _EPS)
    dist = np.clip(dist, abs(len1 - len2) + 1e-4, max_reach * (len1 + len2))
    x = (len1**2 - len2**2 + dist**2) / (2 * dist)
    r = np.sqrt(np.maximum(len1**2 - x**2, 0.0))
    side = normalize(orthogonal_part(pole, dn))
    middle = root + x * dn + r * side
    return middle, root + dist * dn


def reach_ok(
    root: np.ndarray, target: np.ndarray, len1: float, len2: float, margin: float
) -> np.ndarray:
    """``(T,)`` bool: the target lies within ``margin * (len1 + len2)`` of the root."""
    return np.linalg.norm(target - root, axis=-1) <= margin * (len1 + len2)


def min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend of ``s`` in [0, 1]: zero velocity and acceleration at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def smooth_upper(x: np.ndarray, width: int) -> np.ndarray:
    """A smooth curve never below ``x``: running max over ``width`` frames, then a Gaussian
    whose support fits inside that window."""
    if width < 2:
        return x.copy()
    return gaussian_filter1d(
        maximum_filter1d(x, width, mode="nearest"), width / 6.0, mode="nearest", truncate=2.9
    )


def smooth_lower(x: np.ndarray, width: int) -> np.ndarray:
    """A smooth curve never above ``x`` (the mirror of :func:`smooth_upper`)."""
    if width < 2:
        return x.copy()
    return gaussian_filter1d(
        minimum_filter1d(x, width, mode="nearest"), width / 6.0, mode="nearest", truncate=2.9
    )


def yaw_matrix(yaw: np.ndarray) -> np.ndarray:
    """``(T, 3, 3)`` rotations about world z."""
    c, s = np.cos(yaw), np.sin(yaw)
    o, z = np.ones_like(yaw), np.zeros_like(yaw)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )
