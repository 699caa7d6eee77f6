"""Exact nearest surface point queries for the few hundred bodies of a control step.

A KD-tree answers one such query in about 110 us right after a physics step (its nodes are no
longer in cache); this index answers it in about 30: the points are split once into leaves of
``leaf`` points with axis-aligned bounds, and each query scans the leaf nearest to it first,
then only the leaves whose bound is closer than the best point found so far. The answer is the
exact nearest point (a leaf is skipped only when none of its points can be nearer).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _scan(pts, start, end, x, y, z, best, best_i):
    for p in range(start, end):
        dx, dy, dz = pts[p, 0] - x, pts[p, 1] - y, pts[p, 2] - z
        d = dx * dx + dy * dy + dz * dz
        if d < best:
            best, best_i = d, p
    return best, best_i


@njit(cache=True, nogil=True)
def _nearest(q, pts, starts, ends, lo, hi, lb):
    """Squared distance and (reordered) index of the nearest of ``pts`` to each row of ``q``."""
    m, n_leaves = q.shape[0], starts.shape[0]
    dist2 = np.empty(m)
    idx = np.empty(m, np.int64)
    for i in range(m):
        x, y, z = q[i, 0], q[i, 1], q[i, 2]
        first = 0
        for leaf in range(n_leaves):
            dx = max(lo[leaf, 0] - x, 0.0, x - hi[leaf, 0])
            dy = max(lo[leaf, 1] - y, 0.0, y - hi[leaf, 1])
            dz = max(lo[leaf, 2] - z, 0.0, z - hi[leaf, 2])
            lb[leaf] = dx * dx + dy * dy + dz * dz
            if lb[leaf] < lb[first]:
                first = leaf
        best, best_i = _scan(pts, starts[first], ends[first], x, y, z, np.inf, -1)
        for leaf in range(n_leaves):
            if leaf != first and lb[leaf] < best:
                best, best_i = _scan(pts, starts[leaf], ends[leaf], x, y, z, best, best_i)
        dist2[i], idx[i] = best, best_i
    return dist2, idx


@njit(cache=True, nogil=True)
def _gaps(body_pos, opos, omat, pts, starts, ends, lo, hi, lb):
    """World vectors ``(N, B, 3)`` from each body to its nearest surface point and their
    lengths ``(N, B)``; the points are in the object frame (pose ``opos``, ``omat``)."""
    n, b = body_pos.shape[0], body_pos.shape[1]
    rel = np.empty((n * b, 3))
    for i in range(n):
        for j in range(b):
            dx = body_pos[i, j, 0] - opos[0]
            dy = body_pos[i, j, 1] - opos[1]
            dz = body_pos[i, j, 2] - opos[2]
            for t in range(3):
                rel[i * b + j, t] = dx * omat[0, t] + dy * omat[1, t] + dz * omat[2, t]
    dist2, idx = _nearest(rel, pts, starts, ends, lo, hi, lb)
    gaps = np.empty((n, b, 3))
    dist = np.empty((n, b))
    for i in range(n):
        for j in range(b):
            q = i * b + j
            gx, gy, gz = (
                pts[idx[q], 0] - rel[q, 0],
                pts[idx[q], 1] - rel[q, 1],
                pts[idx[q], 2] - rel[q, 2],
            )
            for t in range(3):
                gaps[i, j, t] = omat[t, 0] * gx + omat[t, 1] * gy + omat[t, 2] * gz
            dist[i, j] = np.sqrt(dist2[q])
    return gaps, dist


class SurfaceIndex:
    """Nearest-point index over an object's surface samples ``(P, 3)`` (object frame)."""

    def __init__(self, points: np.ndarray, leaf: int = 32):
        points = np.ascontiguousarray(points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise ValueError(f"surface points must be a non-empty (P, 3) array, got {points.shape}")
        if leaf < 1:
            raise ValueError(f"leaf must be at least 1, got {leaf}")
        self.points = points
        order: list[np.ndarray] = []
        bounds: list[np.ndarray] = []
        self._split(np.arange(len(points)), leaf, order, bounds)
        self.order = np.array(order)
        self._pts = points[self.order]
        self._starts = np.array([s for s, _ in bounds])
        self._ends = np.array([e for _, e in bounds])
        self._lo = np.array([self._pts[s:e].min(0) for s, e in bounds])
        self._hi = np.array([self._pts[s:e].max(0) for s, e in bounds])
        self._lb = np.empty(len(bounds))

    def _split(self, idx: np.ndarray, leaf: int, order: list, bounds: list) -> None:
        """Median splits along the widest axis until every leaf holds at most ``leaf``."""
        if len(idx) <= leaf:
            bounds.append((len(order), len(order) + len(idx)))
            order.extend(idx.tolist())
            return
        p = self.points[idx]
        axis = int(np.argmax(p.max(0) - p.min(0)))
        idx = idx[np.argsort(p[:, axis], kind="stable")]
        half = len(idx) // 2
        self._split(idx[:half], leaf, order, bounds)
        self._split(idx[half:], leaf, order, bounds)

    def query(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance ``(M,)`` to and index ``(M,)`` into ``points`` of the nearest point of
        each query ``(M, 3)``."""
        q = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, 3)
        dist2, idx = _nearest(q, self._pts, self._starts, self._ends, self._lo, self._hi, self._lb)
        return np.sqrt(dist2), self.order[idx]

    def gaps(
        self, body_pos: np.ndarray, object_pos: np.ndarray, object_mat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """World vectors ``(N, B, 3)`` from world points ``body_pos`` ``(N, B, 3)`` to their
        nearest surface point of the object at ``object_pos`` ``(3,)``, rotation
        ``object_mat`` ``(3, 3)``, and their lengths ``(N, B)``."""
        return _gaps(
            body_pos,
            object_pos,
            object_mat,
            self._pts,
            self._starts,
            self._ends,
            self._lo,
            self._hi,
            self._lb,
        )
