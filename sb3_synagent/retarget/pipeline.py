"""Retarget one clip onto our humanoid: build the Interact Mesh on the source, solve, check.

The mesh's vertices per frame: each person's joints, ``object_points`` of the object's surface
(farthest-point sampled, posed by the clip) and floor anchors under each source foot joint
(so the mesh also holds the feet's relation to the ground). All people are solved jointly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from sb3_synagent.body.geoms import sole_heights
from sb3_synagent.body.kinematics import Skeleton, world_quats
from sb3_synagent.body.shape import check_shape
from sb3_synagent.body.skeleton import FOOT_BODIES, HAND_BODIES, HandsMode, body_names
from sb3_synagent.common.rotations import quat_to_matrix
from sb3_synagent.motion.clip import AgentMotion, Clip
from sb3_synagent.retarget.direct import source_angles
from sb3_synagent.retarget.mesh import MeshForm, Weights, build_mesh, farthest_points
from sb3_synagent.retarget.palms import Solid, place_palms
from sb3_synagent.retarget.smoothing import SmoothConfig, smooth_motion
from sb3_synagent.retarget.soles import level_toes
from sb3_synagent.retarget.solver import Problem, SolverConfig, solve


@dataclass
class RetargetConfig:
    """:param hands: ``none`` solves the 22 body joints (the clip keeps only those), ``full``
        all 52
    :param object_points: object surface points in the mesh
    :param foot_still_speed: a source foot moving slower than this (m/s, horizontal) is held
        still (the paper's "0.01", read as 0.01 m per frame at 30 fps)
    :param floor_anchors: floor points under the source's feet join the mesh
    :param grip_depth: with ``hands: none``, lay each closed hand on the object, a touching one
        this many metres inside its surface (:func:`~sb3_synagent.retarget.palms.place_palms`;
        e.g. 0.02); None (the default, what the shipped models were trained on): the wrists
        as solved, which leaves the closed hand box piercing what it carries
    :param sole_floor: the floor term keeps each foot joint as high as its flat sole needs
        (:func:`~sb3_synagent.body.geoms.sole_heights`), not only at or above the floor, and
        each foot joint as high above that as the source's is above its own lowest: the mesh
        keeps the source's pelvis height, so a source person shorter than the agent otherwise
        sinks the agent's feet into the floor (the synthetic short subject's by up to 10 cm)
        and a taller one lifts them off it. False (the default, what the shipped models were
        trained on): joints at or above the floor only
    :param scale_heights: the mesh is built on each source person's heights scaled by the
        agent's leg length over theirs (their joints' ``z``, the floor's at 0; the object and
        the touching hands' places on it as they are): the mesh otherwise keeps a source
        person's pelvis height, so the agent of a shorter person walks crouched; the solve's
        ``contact`` weight is then at least :data:`SCALED_CONTACT`. False (the default, what
        the shipped models were trained on): the heights as they are
    """

    hands: HandsMode = "full"
    mesh_form: MeshForm = "edges"
    mesh_weights: Weights = "uniform"
    object_points: int = 64
    foot_still_speed: float = 0.3
    floor_anchors: bool = True
    grip_depth: float | None = None
    sole_floor: bool = False
    scale_heights: bool = False
    solver: SolverConfig = field(default_factory=SolverConfig)


@dataclass
class RetargetResult:
    """:param problem: what was solved (its mesh scores any other motion of the clip)
    :param source_joints: ``(T, N, B, 3)`` the source's joints the mesh was built on"""

    clip: Clip
    bad_frames: list[int]
    seconds: float
    problem: Problem
    source_joints: np.ndarray

    @property
    def fps(self) -> float:
        return self.clip.n_frames / max(self.seconds, 1e-9)


def _leg_length(pos: np.ndarray, names: tuple[str, ...]) -> float:
    """Mean hip-knee-ankle length over both legs and all frames of ``pos`` ``(T, B, 3)``."""
    total = 0.0
    for side in "LR":
        hip, knee, ankle = (names.index(f"{side}_{b}") for b in ("Hip", "Knee", "Ankle"))
        total += np.linalg.norm(pos[:, hip] - pos[:, knee], axis=-1).mean()
        total += np.linalg.norm(pos[:, knee] - pos[:, ankle], axis=-1).mean()
    return total / 2


def _leg_ratio(
    beta: np.ndarray, pos: np.ndarray, hands: HandsMode, names: tuple[str, ...]
) -> float:
    """The agent's (shape ``beta``) hip-knee-ankle length over the source's (``pos``
    ``(T, B, 3)``)."""
    target = _leg_length(Skeleton.from_shape(beta, hands).tpose_positions()[None], names)
    return target / _leg_length(pos, names)


def mesh_vertices(
    joints: np.ndarray,
    clip: Clip,
    surface_points: np.ndarray,
    config: RetargetConfig,
    names: tuple[str, ...],
    anchors_from: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(T, V, 3)`` vertices (joints ``(T, N, B, 3)`` first, then fixed ones) and the fixed
    ones alone. Floor anchors sit under the feet of ``anchors_from`` (default: ``joints``)."""
    t, n, b = joints.shape[:3]
    pick = farthest_points(surface_points, config.object_points)
    rot = quat_to_matrix(clip.object_quat)
    obj = np.einsum("tij,kj->tki", rot, surface_points[pick]) + clip.object_pos[:, None]
    fixed = [obj]
    if config.floor_anchors:
        feet = [names.index(f) for f in FOOT_BODIES if f in names]
        src = joints if anchors_from is None else anchors_from
        anchors = src[:, :, feet].reshape(t, -1, 3).copy()
        anchors[..., 2] = 0.0
        fixed.append(anchors)
    fixed_arr = np.concatenate(fixed, 1)
    return np.concatenate([joints.reshape(t, n * b, 3), fixed_arr], 1), fixed_arr


def build_problem(
    clip: Clip,
    surface_points: np.ndarray,
    shapes: list[np.ndarray],
    config: RetargetConfig,
    object_planes: list[np.ndarray] | None = None,
) -> tuple[Problem, np.ndarray]:
    """The solver's problem for ``clip`` onto bodies of ``shapes``, and the source joints.

    :param object_planes: the object's convex parts as face planes (see
        :func:`~sb3_synagent.retarget.report.part_planes`): joints are kept out of them"""
    names = body_names(config.hands)
    src = np.stack([a.body_pos[:, [a.body_index(n) for n in names]] for a in clip.agents], 1)
    if not np.isfinite(src).all():
        frame = int(np.argwhere(~np.isfinite(src))[0][0])
        raise ValueError(
            f"clip '{clip.name}': field 'body_pos' is not finite (first at frame "
            f"{frame}); nothing to retarget there"
        )
    unscaled = src
    if config.scale_heights:  # each person's heights to the agent's leg length
        src = src.copy()
        for i, beta in enumerate(shapes):
            src[:, i, :, 2] *= _leg_ratio(beta, src[:, i], config.hands, names)
    verts, fixed = mesh_vertices(src, clip, surface_points, config, names)
    n_joints = src.shape[1] * src.shape[2]
    movable = np.zeros(verts.shape[1], bool)
    movable[:n_joints] = True
    mesh = build_mesh(verts, movable, config.mesh_form, config.mesh_weights)
    feet = np.array([names.index(f) for f in FOOT_BODIES])
    step = np.zeros(src.shape[:2] + (len(feet),))
    step[1:] = np.linalg.norm(np.diff(src[:, :, feet, :2], axis=0), axis=-1)
    still = step < config.foot_still_speed / clip.fps
    still[0] = False
    root_pos = src[:, :, 0].copy()
    for i, beta in enumerate(shapes):
        if not config.scale_heights:  # the start: the pelvis raised by the legs' difference
            ratio = _leg_ratio(beta, src[:, i], config.hands, names)
            root_pos[:, i, 2] += (ratio - 1.0) * _leg_length(src[:, i], names)
    root_rot = np.stack([quat_to_matrix(a.root_quat) for a in clip.agents], 1)
    angles = np.stack([source_angles(a, names) for a in clip.agents], 1)
    hand_idx = np.array([names.index(h) for h in HAND_BODIES])
    touching = np.stack(
        [a.contact[:, [a.body_index(h) for h in HAND_BODIES]] == 1 for a in clip.agents], 1
    )
    floor, foot_height = (
        _feet(names, feet, shapes, src[..., 2]) if config.sole_floor else (None, None)
    )
    problem = Problem(
        names,
        mesh,
        verts,
        fixed,
        root_pos,
        root_rot,
        angles,
        feet,
        still,
        np.stack(shapes),
        clip.fps,
        hand_idx,
        touching,
        object_planes,
        clip.object_pos,
        quat_to_matrix(clip.object_quat),
        floor,
        foot_height,
        hand_source=unscaled[:, :, hand_idx] if config.scale_heights else None,
    )
    return problem, src


SCALED_CONTACT = 1000.0  #: the least ``contact`` weight with ``scale_heights``


def _solver_config(config: RetargetConfig) -> SolverConfig:
    """``config.solver``, its ``contact`` weight at least :data:`SCALED_CONTACT` with
    ``scale_heights`` (the scaled mesh pulls the hands towards the scaled heights: at the
    default 100 the synthetic short subject's ended 10 cm above its places on the box)."""
    w = config.solver.weights
    if not config.scale_heights or w.contact >= SCALED_CONTACT:
        return config.solver
    return replace(config.solver, weights=replace(w, contact=SCALED_CONTACT))


def _feet(names: tuple[str, ...], feet: np.ndarray, shapes: list[np.ndarray], src_z):
    """The floor terms' heights: ``(N, B)`` each joint's least (its flat sole's for a foot
    joint, else 0) and ``(T, N, F)`` each foot joint's to keep: that least height plus the
    source's joint height above its own lowest in the clip (``src_z`` ``(T, N, B)``; ``feet``:
    the foot joints' indices), so a foot planted in the source is planted on the agent,
    whatever either's leg length."""
    floor = np.zeros((len(shapes), len(names)))
    for i, beta in enumerate(shapes):
        for name, height in sole_heights(beta).items():
            floor[i, names.index(name)] = height
    lift = src_z[..., feet] - src_z[..., feet].min(axis=0)
    return floor, floor[:, feet] + lift


def retarget_clip(
    clip: Clip,
    surface_points: np.ndarray,
    shapes: list | None = None,
    config: RetargetConfig | None = None,
    progress=None,
    smooth: SmoothConfig | None = None,
    object_planes: list[np.ndarray] | None = None,
    object_solids: list[Solid] | None = None,
) -> RetargetResult:
    """``clip`` on our humanoid with ``shapes`` (one ``(10,)`` per person; template for None);
    ``object_planes``: the object's convex parts, to keep the joints out of it; with
    ``object_solids`` (:func:`~sb3_synagent.retarget.palms.convex_solids`) as well, the closed
    hands of ``hands: none`` are laid on it (:func:`~sb3_synagent.retarget.palms.place_palms`).

    Frames where the solver failed (not finite, or ended worse than it started) are listed
    in ``bad_frames``; the caller decides (the CLI never writes such a clip silently)."""
    config = config or RetargetConfig()
    shapes = [check_shape(s) for s in (shapes or [None] * clip.n_agents)]
    if len(shapes) != clip.n_agents:
        raise ValueError(f"clip '{clip.name}' has {clip.n_agents} people, got {len(shapes)} shapes")
    start = time.perf_counter()
    problem, src = build_problem(clip, surface_points, shapes, config, object_planes)
    sol = solve(problem, _solver_config(config), progress)
    if smooth is not None:
        root, quat, angles = smooth_motion(
            sol.root_pos, world_quats(sol.root_rot), sol.angles, clip.fps, smooth
        )
        sol.root_pos, sol.root_rot = np.ascontiguousarray(root), quat_to_matrix(quat)
        sol.angles = np.ascontiguousarray(angles)
    agents = []
    for i, (person, beta) in enumerate(zip(clip.agents, shapes)):
        skel = Skeleton.from_shape(beta, config.hands)
        root_quat = world_quats(sol.root_rot[:, i])
        sol.angles[:, i] = level_toes(skel, sol.root_pos[:, i], root_quat, sol.angles[:, i])
        grip = config.grip_depth if config.hands == "none" else None
        if grip is not None and object_planes is not None and object_solids is not None:
            assert problem.hand_contact is not None and problem.object_pos is not None
            assert problem.object_rot is not None
            sol.angles[:, i] = place_palms(
                skel,
                sol.root_pos[:, i],
                root_quat,
                sol.angles[:, i],
                problem.hand_contact[:, i],
                problem.object_pos,
                problem.object_rot,
                object_planes,
                object_solids,
                grip,
            )
        pos, rot = skel.forward_angles(sol.root_pos[:, i], root_quat, sol.angles[:, i])
        labels = person.contact[:, [person.body_index(n) for n in skel.names]]
        agents.append(
            AgentMotion(
                skel.names, pos, world_quats(rot), labels, sol.angles[:, i], "synagent", beta.copy()
            )
        )
    bad = np.flatnonzero(~sol.converged).tolist()
    meta = {
        **clip.meta,
        "retarget": {
            "method": "interact_mesh",
            "mesh": config.mesh_form,
            "weights": config.mesh_weights,
            "hands": config.hands,
            "grip_depth": config.grip_depth if config.hands == "none" else None,  # None: as solved
            "sole_floor": config.sole_floor,
            "scale_heights": config.scale_heights,
            "source_skeleton": clip.agents[0].skeleton,
            "smooth": None if smooth is None else smooth.__dict__,
        },
    }
    out = clip.with_agents(agents, meta=meta)
    return RetargetResult(out, bad, time.perf_counter() - start, problem, src)
