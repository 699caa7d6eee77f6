"""The Interact Mesh retargeting solve: every person of a clip at once, window by window.

Per frame the objective is the paper's: mesh (Laplacian) consistency + temporal smoothness +
joint position limits + joint speed limits + foot-skate, plus a floor term (the mesh holds the
floor only through anchors under the feet, so nothing else stops a joint going below it).
Variables per person and frame: root position, a root rotation correction (rotation vector)
and the hinge angles in the simulator's convention. Frames are solved ``window`` at a time by
L-BFGS, each window warm-started from the source carrying the previous window's last
correction, its first frame tied to the previous window's last; ``window=1`` is the paper's
per-frame solve warm-started from the previous frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from sb3_synagent.body.skeleton import joint_range_deg
from sb3_synagent.retarget import energy as en
from sb3_synagent.retarget.bridge import DTYPE, BridgeBody, axis_angle, euler_xyz
from sb3_synagent.retarget.mesh import InteractMesh


@dataclass
class SolverWeights:
    """Weights of the objective's terms (mesh energy in m^2, angles in rad)."""

    mesh: float = 1.0
    smooth: float = 0.02
    limits: float = 100.0
    speed: float = 10.0
    skate: float = 20.0
    ground: float = 100.0


@dataclass
class SolverConfig:
    """:param window: frames solved together (1 = the paper's per-frame solve)
    :param iters: L-BFGS iterations per window
    :param joint_speed_limit: rad/s
    """

    window: int = 64
    iters: int = 80
    joint_speed_limit: float = 15.0
    weights: SolverWeights = field(default_factory=SolverWeights)


@dataclass
class Problem:
    """What the solver needs, ``T`` frames, ``N`` people, ``B`` bodies, ``V`` mesh vertices.

    :param source: ``(T, V, 3)`` mesh vertices of the source: the people's joints first
        (person by person, ``B`` each), then fixed vertices (object points, floor anchors)
    :param fixed: ``(T, V - N B, 3)`` the fixed vertices (the same in the target)
    :param init_root_pos: ``(T, N, 3)``; ``init_root_rot``: ``(T, N, 3, 3)``;
        ``init_angles``: ``(T, N, B-1, 3)``: the start (direct transfer)
    :param foot_index: indices of the foot joints among the ``B``; ``foot_still``:
        ``(T, N, F)`` bool, source foot still (from the previous frame)
    :param beta: ``(N, 10)`` the target bodies' shapes
    """

    names: tuple[str, ...]
    mesh: InteractMesh
    source: np.ndarray
    fixed: np.ndarray
    init_root_pos: np.ndarray
    init_root_rot: np.ndarray
    init_angles: np.ndarray
    foot_index: np.ndarray
    foot_still: np.ndarray
    beta: np.ndarray
    fps: float


@dataclass
class Solution:
    root_pos: np.ndarray  # (T, N, 3)
    root_rot: np.ndarray  # (T, N, 3, 3)
    angles: np.ndarray  # (T, N, B-1, 3)
    body_pos: np.ndarray  # (T, N, B, 3)
    frame_energy: np.ndarray  # (T,) final objective per window, spread over its frames
    converged: np.ndarray  # (T,) bool


def solve(problem: Problem, config: SolverConfig | None = None, progress=None) -> Solution:
    """Retarget every frame of ``problem``; ``progress(n)`` is told of each window's frames."""
    config = config or SolverConfig()
    p = problem
    t_total, n_people = p.init_root_pos.shape[:2]
    body = BridgeBody(p.names)
    betas = [torch.tensor(b, dtype=DTYPE) for b in p.beta]
    ranges = np.deg2rad(np.stack([joint_range_deg(n) for n in p.names[1:]]))
    low = torch.tensor(ranges[..., 0], dtype=DTYPE)
    high = torch.tensor(ranges[..., 1], dtype=DTYPE)
    speed = config.joint_speed_limit / p.fps
    w = config.weights
    out_pos = np.empty_like(p.init_root_pos)
    out_rot = np.empty_like(p.init_root_rot)
    out_ang = np.empty_like(p.init_angles)
    out_body = np.empty((t_total, n_people, len(p.names), 3))
    frame_energy = np.zeros(t_total)
    converged = np.ones(t_total, bool)
    prev = None  # (root_pos, root_rot, angles, feet) of the last solved frame, and its offsets
    for t0 in range(0, t_total, config.window):
        t1 = min(t0 + config.window, t_total)
        op = en.MeshOperator(p.mesh, p.source, t0, t1)
        rp0 = torch.tensor(p.init_root_pos[t0:t1], dtype=DTYPE)
        rr0 = torch.tensor(p.init_root_rot[t0:t1], dtype=DTYPE)
        an0 = torch.tensor(p.init_angles[t0:t1], dtype=DTYPE)
        # one flat parameter vector: root position, root rotation and hinge corrections
        sizes = [rp0.numel(), rp0.numel(), an0.numel()]
        x = torch.zeros(sum(sizes), dtype=DTYPE)
        if prev is not None:  # warm start: carry the previous frame's correction
            x[:sizes[0]] = prev["d_pos"].expand_as(rp0).reshape(-1)
            x[sizes[0]:sizes[0] + sizes[1]] = prev["d_rot"].expand_as(rp0).reshape(-1)
            x[sizes[0] + sizes[1]:] = prev["d_ang"].expand_as(an0).reshape(-1)
        x.requires_grad_(True)

        def parts():
            a, b, _ = torch.split(x, sizes)
            return a.view_as(rp0), b.view_as(rp0), _.view_as(an0)
        fixed = torch.tensor(p.fixed[t0:t1], dtype=DTYPE)
        still = torch.tensor(p.foot_still[t0:t1])

        def pose():
            d_pos, d_rot, d_ang = parts()
            root_pos = rp0 + d_pos
            root_rot = axis_angle(d_rot) @ rr0
            angles = an0 + d_ang
            joints = []
            for i in range(n_people):
                pos_i, _ = body.forward(root_pos[:, i], root_rot[:, i],
                                        euler_xyz(angles[:, i]), betas[i])
                joints.append(pos_i)
            return root_pos, root_rot, angles, torch.stack(joints, 1)  # (W, N, B, 3)

        def with_prev(x, key):
            return x if prev is None else torch.cat([prev[key][None], x])

        def objective():
            root_pos, root_rot, angles, joints = pose()
            verts = torch.cat([joints.reshape(t1 - t0, -1, 3), fixed], 1)
            feet = joints[:, :, p.foot_index]
            loss = w.mesh * op.energy(verts)
            loss = loss + w.smooth * (en.smoothness(with_prev(angles, "angles"))
                                      + en.smoothness(with_prev(root_pos, "root_pos"))
                                      + en.smoothness(with_prev(root_rot, "root_rot")))
            loss = loss + w.limits * en.joint_limits(angles, low, high)
            loss = loss + w.speed * en.joint_speed(with_prev(angles, "angles"), speed)
            skate_still = still if prev is not None else still[1:]
            loss = loss + w.skate * en.foot_skate(with_prev(feet, "feet"), skate_still)
            loss = loss + w.ground * en.ground(joints[..., 2])
            return loss

        opt = torch.optim.LBFGS([x], max_iter=config.iters, history_size=20,
                                tolerance_grad=1e-9, tolerance_change=1e-12,
                                line_search_fn="strong_wolfe")

        def closure():
            opt.zero_grad()
            loss = objective()
            loss.backward()
            return loss
        start = float(objective().detach())
        opt.step(closure)
        with torch.no_grad():
            final = float(objective())
            root_pos, root_rot, angles, joints = pose()
        ok = np.isfinite(final) and final <= start + 1e-9 and all(
            bool(torch.isfinite(x).all()) for x in (root_pos, root_rot, angles))
        out_pos[t0:t1] = root_pos.numpy()
        out_rot[t0:t1] = root_rot.numpy()
        out_ang[t0:t1] = angles.numpy()
        out_body[t0:t1] = joints.numpy()
        frame_energy[t0:t1] = final / (t1 - t0)
        converged[t0:t1] = ok
        d_pos, d_rot, d_ang = (v.detach()[-1] for v in parts())
        prev = {"root_pos": root_pos[-1], "root_rot": root_rot[-1], "angles": angles[-1],
                "feet": joints[-1][:, p.foot_index], "d_pos": d_pos, "d_rot": d_rot,
                "d_ang": d_ang}
        if progress is not None:
            progress(t1 - t0)
    return Solution(out_pos, out_rot, out_ang, out_body, frame_energy, converged)
