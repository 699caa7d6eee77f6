"""The terms of the retargeting objective (torch, summed over a window of frames).

Each is a small function of tensors; :mod:`~sb3_synagent.retarget.solver` weights and adds
them. ``W`` frames, ``N`` people, ``B`` bodies, ``J = B - 1`` hinged bodies.
"""

from __future__ import annotations

import torch

from sb3_synagent.retarget.mesh import InteractMesh


class MeshOperator:
    """An :class:`InteractMesh` restricted to frames ``[t0, t1)``, as torch index tensors, with
    the source side precomputed."""

    def __init__(self, mesh: InteractMesh, source, t0: int, t1: int):
        rows = (mesh.row_frame >= t0) & (mesh.row_frame < t1)
        ids = torch.as_tensor(rows.nonzero()[0])
        first = int(ids[0]) if len(ids) else 0
        coef_rows = (mesh.frame >= t0) & (mesh.frame < t1)
        self.row = torch.as_tensor(mesh.row[coef_rows] - first)
        self.index = torch.as_tensor((mesh.frame[coef_rows] - t0) * mesh.n_vertices
                                     + mesh.vertex[coef_rows])
        self.coef = torch.as_tensor(mesh.coef[coef_rows])[:, None]
        self.weight = torch.as_tensor(mesh.row_weight[rows])
        self.n_rows = int(rows.sum())
        self.target = self.apply(torch.as_tensor(source[t0:t1]))

    def apply(self, points: torch.Tensor) -> torch.Tensor:
        """``(R, 3)`` rows of the operator on ``points`` ``(W, V, 3)``."""
        flat = points.reshape(-1, 3)[self.index] * self.coef
        return flat.new_zeros((self.n_rows, 3)).index_add_(0, self.row, flat)

    def energy(self, points: torch.Tensor) -> torch.Tensor:
        d = self.apply(points) - self.target
        return (self.weight * (d * d).sum(1)).sum()


def smoothness(seq: torch.Tensor) -> torch.Tensor:
    """``sum |x_t - x_{t-1}|^2`` over a sequence ``(W + 1, ...)`` whose first entry is the
    previous (fixed) frame."""
    return ((seq[1:] - seq[:-1]) ** 2).sum()


def joint_limits(angles: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """Squared excess of hinge angles ``(W, N, J, 3)`` outside ``[low, high]`` ``(J, 3)``."""
    return (torch.relu(low - angles) ** 2 + torch.relu(angles - high) ** 2).sum()


def joint_speed(angles: torch.Tensor, limit: float) -> torch.Tensor:
    """Squared excess of per-frame hinge changes over ``limit`` (rad per frame); ``angles``
    ``(W + 1, ...)`` with the previous frame first."""
    return (torch.relu((angles[1:] - angles[:-1]).abs() - limit) ** 2).sum()


def foot_skate(feet: torch.Tensor, still: torch.Tensor) -> torch.Tensor:
    """``sum |p_t - p_{t-1}|^2`` over foot joints ``(W + 1, N, F, 3)`` on the frames where the
    source foot is still (``still``: ``(W, N, F)`` bool)."""
    step = ((feet[1:] - feet[:-1]) ** 2).sum(-1)
    return (step * still).sum()


def ground(z: torch.Tensor, clearance: float = 0.0) -> torch.Tensor:
    """Squared depth of joints below ``clearance`` (heights ``(W, N, B)``)."""
    return (torch.relu(clearance - z) ** 2).sum()
