"""The Interact Mesh retargeting solve: per frame, every person of the clip at once.

Per frame the objective is the paper's, as a sum of squared residuals: mesh (Laplacian)
consistency + temporal smoothness + joint position limits + joint speed limits + foot skate,
plus a floor term (the mesh holds the floor only through anchors under the feet, so nothing
else stops a joint going below it). Each frame is solved by Levenberg-Marquardt with analytic
derivatives (:mod:`~sb3_synagent.retarget.jacobian`), warm-started from the previous frame:
the start is the source's pose plus the previous frame's correction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.skeleton import HandsMode, joint_range_deg
from sb3_synagent.common.rotations import axis_angle_to_matrix
from sb3_synagent.retarget.jacobian import FrameKinematics
from sb3_synagent.retarget.mesh import InteractMesh


@dataclass
class SolverWeights:
    """Weights of the objective's terms (squared residuals: mesh in m, angles in rad).

    ``contact`` is ours, not the paper's: a hand the source labels as touching the object is
    held where the source's hand is relative to the object (the same object, so the same
    place); the mesh alone trades hand placement against the whole body's shape. So is
    ``penetration``: the squared depth of joints inside the object's convex parts; and
    ``sole``: each foot joint as high above its flat sole's height as the source's is above
    its own lowest (where the problem gives those heights: ``Problem.foot_height``)."""

    mesh: float = 1.0
    smooth: float = 0.02
    limits: float = 100.0
    speed: float = 10.0
    skate: float = 50.0
    ground: float = 10000.0
    contact: float = 100.0
    penetration: float = 10000.0
    sole: float = 1000.0


@dataclass
class SolverConfig:
    """:param iters: Levenberg-Marquardt iterations per frame (at most)
    :param tolerance: stop when the cost falls by less than this fraction
    :param restart_ratio: a frame whose cost ends above this multiple of the previous frame's
        is solved again from the source's pose, and the better end kept
    :param joint_speed_limit: rad/s
    """

    iters: int = 20
    tolerance: float = 1e-6
    restart_ratio: float = 1.25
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
    :param hand_index: indices of the hand joints among the ``B``; ``hand_contact``:
        ``(T, N, H)`` bool, source hand labelled +1
    :param object_planes: per convex part of the object, its face planes ``(F, 4)`` (object
        frame, ``n . x + d <= 0`` inside); ``object_pos`` ``(T, 3)``, ``object_rot``
        ``(T, 3, 3)``: the object's pose
    :param floor: ``(N, B)`` the least height of each joint (the floor term's): 0, or for a
        foot joint its height above a flat sole (None: 0 for every joint)
    :param foot_height: ``(T, N, F)`` the height each foot joint is to keep (the ``sole``
        term; None: no such term)
    :param hand_source: ``(T, N, H, 3)`` where the ``contact`` term holds the touching hands
        (None: the source's hand joints in ``source``)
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
    hand_index: np.ndarray | None = None
    hand_contact: np.ndarray | None = None
    object_planes: list[np.ndarray] | None = None
    object_pos: np.ndarray | None = None
    object_rot: np.ndarray | None = None
    floor: np.ndarray | None = None
    foot_height: np.ndarray | None = None
    hand_source: np.ndarray | None = None


@dataclass
class Solution:
    root_pos: np.ndarray  # (T, N, 3)
    root_rot: np.ndarray  # (T, N, 3, 3)
    angles: np.ndarray  # (T, N, B-1, 3)
    body_pos: np.ndarray  # (T, N, B, 3)
    frame_cost: np.ndarray  # (T,) final objective
    converged: np.ndarray  # (T,) bool
    restarts: int = 0  # frames solved again from the source's pose


class _FrameMesh:
    """The mesh rows of one frame as a dense matrix on that frame's vertices."""

    def __init__(self, mesh: InteractMesh, source: np.ndarray, t: int, n_joints: int):
        lo, hi = np.searchsorted(mesh.row_frame, [t, t + 1])
        clo, chi = np.searchsorted(mesh.frame, [t, t + 1])
        mat = np.zeros((hi - lo, mesh.n_vertices))
        np.add.at(mat, (mesh.row[clo:chi] - lo, mesh.vertex[clo:chi]), mesh.coef[clo:chi])
        mat *= np.sqrt(mesh.row_weight[lo:hi])[:, None]
        self.joints = mat[:, :n_joints]
        # fixed vertices are the same in source and target: only the joints' part remains
        self.target = mat[:, :n_joints] @ source[t, :n_joints]


def solve(problem: Problem, config: SolverConfig | None = None, progress=None) -> Solution:
    """Retarget every frame of ``problem``; ``progress(n)`` is told of each solved frame.

    BLAS runs on one thread here: on matrices of a few hundred columns a multi-threaded
    OpenBLAS was 10-200 times slower on this 2-core machine (parallelism belongs to clips)."""
    with threadpool_limits(1, user_api="blas"):
        return _solve(problem, config or SolverConfig(), progress)


def _solve(problem: Problem, config: SolverConfig, progress) -> Solution:
    p, w = problem, config.weights
    t_total, n_people = p.init_root_pos.shape[:2]
    variant: HandsMode = "full" if len(p.names) == 52 else "none"
    kin = [FrameKinematics(Skeleton.from_shape(b, variant)) for b in p.beta]
    n_bodies, n_vars = kin[0].n_bodies, kin[0].n_vars
    ranges = np.deg2rad(np.stack([joint_range_deg(n) for n in p.names[1:]])).reshape(-1, 2)
    # the same for every frame and iteration: identity rows of the variables, the hinge
    # variables' indices and their ranges over all people
    eye = np.eye(n_people * n_vars)
    ang_idx = np.concatenate([i * n_vars + 6 + np.arange(n_vars - 6) for i in range(n_people)])
    eye_ang = eye[ang_idx]
    lo, hi = np.tile(ranges[:, 0], n_people), np.tile(ranges[:, 1], n_people)
    speed = config.joint_speed_limit / p.fps
    floor = 0.0 if p.floor is None else p.floor
    root_pos = p.init_root_pos.copy()
    root_rot = p.init_root_rot.copy()
    angles = p.init_angles.reshape(t_total, n_people, -1).copy()
    body_pos = np.empty((t_total, n_people, n_bodies, 3))
    cost_out = np.zeros(t_total)
    converged = np.ones(t_total, bool)
    correction = None  # previous frame's solution minus its source start
    restarts = 0
    for t in range(t_total):
        fm = _FrameMesh(p.mesh, p.source, t, n_people * n_bodies)
        start = (root_pos[t].copy(), root_rot[t].copy(), angles[t].copy())
        if correction is not None:
            root_pos[t] += correction[0]
            root_rot[t] = np.einsum("nij,njk->nik", correction[1], root_rot[t])
            angles[t] += correction[2]
        prev = (
            None if t == 0 else (root_pos[t - 1], root_rot[t - 1], angles[t - 1], body_pos[t - 1])
        )
        still = p.foot_still[t] if t > 0 else np.zeros_like(p.foot_still[0])
        touch = None
        if (
            p.hand_index is not None
            and p.hand_contact is not None
            and w.contact > 0
            and p.hand_contact[t].any()
        ):
            touch = p.hand_contact[t]
            src_hands = (
                p.source[t, : n_people * n_bodies].reshape(n_people, n_bodies, 3)[:, p.hand_index]
                if p.hand_source is None
                else p.hand_source[t]
            )

        def residuals(rp, rr, an, need_jac):
            res, jacs = [], []
            pos = np.empty((n_people, n_bodies, 3))
            jx = np.zeros((n_people, n_bodies, 3, n_people * n_vars))
            for i in range(n_people):
                pos[i], axes = kin[i].positions(rp[i], rr[i], an[i].reshape(-1, 3))
                if need_jac:
                    jx[i, :, :, i * n_vars : (i + 1) * n_vars] = kin[i].jacobian(pos[i], axes)
            flat_pos = pos.reshape(-1, 3)
            res.append(np.sqrt(w.mesh) * (fm.joints @ flat_pos - fm.target).reshape(-1))
            if need_jac:
                jflat = jx.reshape(n_people * n_bodies, 3, -1)
                jacs.append(
                    np.sqrt(w.mesh)
                    * (fm.joints @ jflat.reshape(len(jflat), -1)).reshape(-1, n_people * n_vars)
                )
            var = np.concatenate(
                [np.concatenate([rp[i], np.zeros(3), an[i]]) for i in range(n_people)]
            )
            ang = an.reshape(-1)
            below, above = np.minimum(ang - lo, 0.0), np.maximum(ang - hi, 0.0)
            res.append(np.sqrt(w.limits) * (below + above))
            if need_jac:
                active = (below < 0) | (above > 0)
                jacs.append(np.sqrt(w.limits) * eye_ang * active[:, None])
            if prev is not None:
                prev_var = np.concatenate(
                    [np.concatenate([prev[0][i], np.zeros(3), prev[2][i]]) for i in range(n_people)]
                )
                d = var - prev_var
                for i in range(n_people):  # root rotation change as a rotation vector
                    d[i * n_vars + 3 : i * n_vars + 6] = _rotvec(rr[i] @ prev[1][i].T)
                res.append(np.sqrt(w.smooth) * d)
                if need_jac:
                    jacs.append(np.sqrt(w.smooth) * eye)
                step = ang - prev[2].reshape(-1)
                over = np.maximum(np.abs(step) - speed, 0.0) * np.sign(step)
                res.append(np.sqrt(w.speed) * over)
                if need_jac:
                    jacs.append(np.sqrt(w.speed) * eye_ang * (over != 0)[:, None])
                feet_now = pos[:, p.foot_index]
                feet_prev = prev[3][:, p.foot_index]
                m = still[..., None].astype(float)
                res.append(np.sqrt(w.skate) * ((feet_now - feet_prev) * m).reshape(-1))
                if need_jac:
                    jf = jx[:, p.foot_index] * m[..., None]
                    jacs.append(np.sqrt(w.skate) * jf.reshape(-1, n_people * n_vars))
            if touch is not None:
                m = touch[..., None].astype(float)
                res.append(
                    np.sqrt(w.contact) * ((pos[:, p.hand_index] - src_hands) * m).reshape(-1)
                )
                if need_jac:
                    jh = jx[:, p.hand_index] * m[..., None]
                    jacs.append(np.sqrt(w.contact) * jh.reshape(-1, n_people * n_vars))
            if p.object_planes is not None and w.penetration > 0:
                flat = pos.reshape(-1, 3)
                local = (flat - p.object_pos[t]) @ p.object_rot[t]
                jflat = jx.reshape(len(flat), 3, -1)
                for eq in p.object_planes:
                    signed = local @ eq[:, :3].T + eq[:, 3]
                    face = signed.argmax(1)
                    depth = np.maximum(-signed[np.arange(len(flat)), face], 0.0)
                    inside = np.flatnonzero(depth > 0)
                    if inside.size == 0:
                        continue
                    res.append(np.sqrt(w.penetration) * depth[inside])
                    if need_jac:
                        normal = eq[face[inside], :3] @ p.object_rot[t].T  # world normals
                        jacs.append(
                            -np.sqrt(w.penetration) * np.einsum("jc,jcv->jv", normal, jflat[inside])
                        )
            if p.foot_height is not None:
                res.append(np.sqrt(w.sole) * (pos[:, p.foot_index, 2] - p.foot_height[t]).ravel())
                if need_jac:
                    jz = jx[:, p.foot_index, 2]
                    jacs.append(np.sqrt(w.sole) * jz.reshape(-1, n_people * n_vars))
            depth = np.minimum(pos[..., 2] - floor, 0.0).reshape(-1)
            res.append(np.sqrt(w.ground) * depth)
            if need_jac:
                jacs.append(
                    np.sqrt(w.ground)
                    * jx[:, :, 2].reshape(-1, n_people * n_vars)
                    * (depth < 0)[:, None]
                )
            r = np.concatenate(res)
            return r, (np.concatenate(jacs) if need_jac else None), pos

        def descend(rp, rr, an):
            """Levenberg-Marquardt from ``(rp, rr, an)``: the end state, its cost, its joint
            positions and the starting cost."""
            r, jac, pos = residuals(rp, rr, an, True)
            cost0 = cost = float(r @ r)
            lam = 1e-3
            for _ in range(config.iters):
                jtj = jac.T @ jac
                g = jac.T @ r
                damp = lam * (np.diag(np.diag(jtj)) + 1e-9 * eye)
                step = np.linalg.solve(jtj + damp, -g)
                nrp, nrr, nan_ = _apply(rp, rr, an, step, n_people, n_vars)
                nr, _, npos = residuals(nrp, nrr, nan_, False)
                new = float(nr @ nr)
                if np.isfinite(new) and new < cost:
                    done = cost - new < config.tolerance * cost
                    rp, rr, an, cost, pos = nrp, nrr, nan_, new, npos
                    lam = max(lam / 3, 1e-9)
                    if done:
                        break
                    r, jac, _ = residuals(rp, rr, an, True)
                else:
                    lam *= 4
                    if lam > 1e8:
                        break
            return rp, rr, an, cost, pos, cost0

        rp, rr, an, cost, pos, cost0 = descend(
            root_pos[t].copy(), root_rot[t].copy(), angles[t].copy()
        )
        if t > 0 and cost > config.restart_ratio * cost_out[t - 1]:
            # the warm start may have led into a poor basin: try the plain source start too
            cold = descend(*(x.copy() for x in start))
            if cold[3] < cost:
                rp, rr, an, cost, pos, _ = cold
                restarts += 1
        root_pos[t], root_rot[t], angles[t], body_pos[t] = rp, rr, an, pos
        cost_out[t] = cost
        converged[t] = bool(np.isfinite(cost) and cost <= cost0 and np.isfinite(pos).all())
        correction = (rp - start[0], np.einsum("nij,nkj->nik", rr, start[1]), an - start[2])
        if progress is not None:
            progress(1)
    return Solution(
        root_pos,
        root_rot,
        angles.reshape(p.init_angles.shape),
        body_pos,
        cost_out,
        converged,
        restarts,
    )


def _apply(rp, rr, an, step, n_people, n_vars):
    s = step.reshape(n_people, n_vars)
    rot = np.einsum("nij,njk->nik", axis_angle_to_matrix(s[:, 3:6]), rr)
    return rp + s[:, :3], rot, an + s[:, 6:]


def _rotvec(r: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix (small angles are all the smoothness term sees)."""
    angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0))
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-8:
        return 0.5 * v
    return v * angle / (2 * np.sin(angle))
