"""The bridge body: our 52-body topology and shape space as differentiable forward kinematics.

It mirrors :class:`~sb3_synagent.body.kinematics.Skeleton` in torch: offsets are affine in the
10-dimensional shape vector, local rotations follow the simulator's hinge convention
(``Rx @ Ry @ Rz``), batched over frames. Bodies of one tree depth are computed together (11 steps
for the full hands instead of 51).

A skeleton made elsewhere (an SMPL-derived humanoid, a MoCap subject) stands differently in its
zero pose: its bones point in slightly other directions (arms a little lowered, knees behind
the hips). ``align`` ``(B, 3, 3)`` holds, per body, the constant rotation from the bridge body's
frame to that skeleton's frame: a child's offset is ``align[parent] @ offset(beta)``. It is the
identity for our own humanoid.
"""

from __future__ import annotations

import numpy as np
import torch

from sb3_synagent.body.shape import SHAPE_BASIS, template_offsets
from sb3_synagent.body.skeleton import BODY_NAMES, parent_indices

DTYPE = torch.float64


def rot_axis(angle: torch.Tensor, axis: int) -> torch.Tensor:
    """``(..., 3, 3)`` rotations about x, y or z by ``angle`` ``(...)``."""
    c, s = torch.cos(angle), torch.sin(angle)
    one, zero = torch.ones_like(angle), torch.zeros_like(angle)
    if axis == 0:
        rows = (one, zero, zero, zero, c, -s, zero, s, c)
    elif axis == 1:
        rows = (c, zero, s, zero, one, zero, -s, zero, c)
    else:
        rows = (c, -s, zero, s, c, zero, zero, zero, one)
    return torch.stack(rows, -1).reshape(angle.shape + (3, 3))


def euler_xyz(angles: torch.Tensor) -> torch.Tensor:
    """The hinge convention: ``Rx(a) @ Ry(b) @ Rz(c)`` for ``angles[..., :] = (a, b, c)``."""
    return rot_axis(angles[..., 0], 0) @ rot_axis(angles[..., 1], 1) @ rot_axis(angles[..., 2], 2)


def axis_angle(v: torch.Tensor) -> torch.Tensor:
    """``(..., 3, 3)`` rotations of rotation vectors ``(..., 3)`` (smooth at zero)."""
    theta2 = (v * v).sum(-1, keepdim=True)[..., None]
    theta = torch.sqrt(theta2 + 1e-24)
    zero = torch.zeros_like(v[..., 0])
    k = torch.stack(
        [zero, -v[..., 2], v[..., 1], v[..., 2], zero, -v[..., 0], -v[..., 1], v[..., 0], zero], -1
    ).reshape(v.shape[:-1] + (3, 3))
    small = theta2 < 1e-8
    a = torch.where(small, 1 - theta2 / 6, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24, (1 - torch.cos(theta)) / (theta2 + 1e-24))
    eye = torch.eye(3, dtype=v.dtype, device=v.device)
    return eye + a * k + b * (k @ k)


class BridgeBody:
    """Differentiable FK over the bodies ``names`` (a root-first subset of the 52)."""

    def __init__(self, names: tuple[str, ...] = BODY_NAMES):
        self.names = tuple(names)
        self.parents = parent_indices(self.names)
        sel = [BODY_NAMES.index(n) for n in self.names]
        self.template = torch.tensor(template_offsets()[sel], dtype=DTYPE)
        self.basis = torch.tensor(SHAPE_BASIS[:, sel], dtype=DTYPE)  # (10, B, 3)
        depth = np.zeros(len(self.names), int)
        for i in range(1, len(self.names)):
            depth[i] = depth[self.parents[i]] + 1
        self.levels = [torch.tensor(np.flatnonzero(depth == d)) for d in range(1, depth.max() + 1)]
        self.level_parents = [torch.tensor(self.parents[lv.numpy()]) for lv in self.levels]

    @property
    def n_bodies(self) -> int:
        return len(self.names)

    def offsets(self, beta: torch.Tensor | None = None) -> torch.Tensor:
        """``(B, 3)`` rest offsets for shape ``beta`` ``(10,)`` (template for None)."""
        if beta is None:
            return self.template
        return self.template * (1 + torch.einsum("k,kbc->bc", beta, self.basis))

    def forward(
        self,
        root_pos: torch.Tensor,
        root_rot: torch.Tensor,
        local_rot: torch.Tensor,
        beta: torch.Tensor | None = None,
        align: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """World positions ``(T, B, 3)`` and rotations ``(T, B, 3, 3)``.

        :param root_pos: ``(T, 3)``; ``root_rot``: ``(T, 3, 3)``
        :param local_rot: ``(T, B-1, 3, 3)`` local rotation of each non-root body
        :param align: ``(B, 3, 3)`` per-body frame alignment (see the module docstring)
        """
        n = root_pos.shape[0]
        off = self.offsets(beta)
        if align is not None:
            off = torch.cat([off[:1], torch.einsum("bij,bj->bi", align[self.parents[1:]], off[1:])])
        pos = root_pos.new_zeros((n, self.n_bodies, 3))
        rot = root_pos.new_zeros((n, self.n_bodies, 3, 3))
        pos[:, 0] = root_pos
        rot[:, 0] = root_rot
        for lv, par in zip(self.levels, self.level_parents):
            prot = rot[:, par]
            pos[:, lv] = pos[:, par] + torch.einsum("tbij,bj->tbi", prot, off[lv])
            rot[:, lv] = prot @ local_rot[:, lv - 1]
        return pos, rot

    def forward_angles(
        self,
        root_pos: torch.Tensor,
        root_rot: torch.Tensor,
        angles: torch.Tensor,
        beta: torch.Tensor | None = None,
        align: torch.Tensor | None = None,
    ):
        """FK from hinge angles ``(T, B-1, 3)``."""
        return self.forward(root_pos, root_rot, euler_xyz(angles), beta, align)

    def tpose(
        self, beta: torch.Tensor | None = None, align: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``(B, 3)`` zero-pose joint positions with the root at the origin."""
        eye = torch.eye(3, dtype=DTYPE)
        local = eye.expand(1, self.n_bodies - 1, 3, 3)
        return self.forward(torch.zeros(1, 3, dtype=DTYPE), eye[None], local, beta, align)[0][0]
