"""The Interact Mesh: Delaunay tetrahedra over people's joints, object points and floor anchors.

Built per frame on the source (scipy's Delaunay) and held as the adjacency for the target. Two
energy forms share one representation, a sparse linear operator ``L`` on the frame's vertices
(rows of coefficients), so that the energy is ``sum_r w_r |(L p_target)_r - (L p_source)_r|^2``:

- ``edges`` (the paper's): one row per tetrahedron edge ``p_i - p_j``, weighted by the number of
  tetrahedra sharing it (the paper sums each tetrahedron's edge vectors);
- ``laplacian`` (Ho, Komura & Tai; OmniRetarget): one row per vertex,
  ``p_j - sum_k w_jk p_k`` over its Delaunay neighbours, ``w`` uniform or inverse-distance.

Rows that touch only fixed vertices (object points, floor anchors: identical in source and
target) are dropped: they are constant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial import Delaunay, QhullError

MeshForm = Literal["edges", "laplacian"]
Weights = Literal["uniform", "inverse_distance"]


@dataclass
class InteractMesh:
    """The operator for ``T`` frames of ``V`` vertices each.

    :param row: ``(E,)`` row of each coefficient; ``frame``, ``vertex``: ``(E,)`` where it reads
    :param coef: ``(E,)`` coefficients
    :param row_frame: ``(R,)`` frame of each row; ``row_weight``: ``(R,)``
    :param n_vertices: ``V``
    """

    row: np.ndarray
    frame: np.ndarray
    vertex: np.ndarray
    coef: np.ndarray
    row_frame: np.ndarray
    row_weight: np.ndarray
    n_vertices: int

    @property
    def n_rows(self) -> int:
        return len(self.row_frame)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """``(R, 3)``: the operator applied to ``points`` ``(T, V, 3)``."""
        flat = points.reshape(-1, 3)[self.frame * self.n_vertices + self.vertex]
        out = np.zeros((self.n_rows, 3))
        np.add.at(out, self.row, self.coef[:, None] * flat)
        return out

    def frame_energy(self, source: np.ndarray, target: np.ndarray, n_frames: int) -> np.ndarray:
        """``(T,)`` energy of ``target`` against ``source`` (both ``(T, V, 3)``), per frame."""
        d = self.apply(target) - self.apply(source)
        return np.bincount(self.row_frame, self.row_weight * (d * d).sum(1), n_frames)


def tetrahedra(points: np.ndarray) -> np.ndarray:
    """``(S, 4)`` Delaunay tetrahedra of ``points`` ``(V, 3)`` (joggled when degenerate)."""
    try:
        return Delaunay(points).simplices
    except QhullError:
        return Delaunay(points, qhull_options="QJ").simplices


_PAIRS = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])


def _frame_edges(simplices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique edges ``(E, 2)`` (i < j) of the tetrahedra and how many tetrahedra share each."""
    e = np.sort(simplices[:, _PAIRS].reshape(-1, 2), axis=1)
    edges, count = np.unique(e, axis=0, return_counts=True)
    return edges, count


def build_mesh(
    source: np.ndarray, movable: np.ndarray, form: MeshForm = "edges", weights: Weights = "uniform"
) -> InteractMesh:
    """The Interact Mesh of ``source`` ``(T, V, 3)`` (tetrahedralised frame by frame).

    :param movable: ``(V,)`` bool, the vertices the target may move (people's joints)
    """
    if form not in ("edges", "laplacian"):
        raise ValueError(f"mesh form must be 'edges' or 'laplacian', got {form!r}")
    if weights not in ("uniform", "inverse_distance"):
        raise ValueError(f"mesh weights must be 'uniform' or 'inverse_distance', got {weights!r}")
    n_frames, n_vertices = source.shape[:2]
    rows, frames, verts, coefs, row_frame, row_weight = [], [], [], [], [], []
    n_rows = 0
    for t in range(n_frames):
        edges, count = _frame_edges(tetrahedra(source[t]))
        if form == "edges":
            keep = movable[edges[:, 0]] | movable[edges[:, 1]]
            edges, count = edges[keep], count[keep]
            k = len(edges)
            r = n_rows + np.arange(k)
            rows += [r, r]
            verts += [edges[:, 0], edges[:, 1]]
            coefs += [np.ones(k), -np.ones(k)]
            frames.append(np.full(2 * k, t))
            row_frame.append(np.full(k, t))
            row_weight.append(count.astype(float))
            n_rows += k
            continue
        # Laplacian coordinates: p_j - sum_k w_jk p_k over the neighbours of j
        both = np.concatenate([edges, edges[:, ::-1]])
        centre, other = both[:, 0], both[:, 1]
        if weights == "uniform":
            w = np.ones(len(both))
        else:
            w = 1.0 / np.maximum(np.linalg.norm(source[t, centre] - source[t, other], axis=1), 1e-6)
        total = np.bincount(centre, w, n_vertices)
        w = w / total[centre]
        touches = movable.copy()
        np.logical_or.at(touches, centre, movable[other])
        keep_v = np.flatnonzero(touches & (total > 0))
        row_of = np.full(n_vertices, -1)
        row_of[keep_v] = n_rows + np.arange(len(keep_v))
        sel = row_of[centre] >= 0
        rows += [row_of[keep_v], row_of[centre[sel]]]
        verts += [keep_v, other[sel]]
        coefs += [np.ones(len(keep_v)), -w[sel]]
        frames.append(np.full(len(keep_v) + int(sel.sum()), t))
        row_frame.append(np.full(len(keep_v), t))
        row_weight.append(np.ones(len(keep_v)))
        n_rows += len(keep_v)
    cat = lambda x, dt: np.concatenate(x).astype(dt) if x else np.zeros(0, dt)  # noqa: E731
    return InteractMesh(
        cat(rows, np.int64),
        cat(frames, np.int64),
        cat(verts, np.int64),
        cat(coefs, float),
        cat(row_frame, np.int64),
        cat(row_weight, float),
        n_vertices,
    )


def farthest_points(points: np.ndarray, k: int) -> np.ndarray:
    """Indices of ``k`` of ``points`` ``(P, 3)`` spread over them (farthest-point sampling,
    deterministic: starts at the point farthest from the centroid)."""
    k = min(k, len(points))
    chosen = [int(np.argmax(np.linalg.norm(points - points.mean(0), axis=1)))]
    dist = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(k - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(points - points[nxt], axis=1))
    return np.array(chosen)
