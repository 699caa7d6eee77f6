"""Retargeting quality, for the retargeted clip and for direct transfer, against the source.

Per clip (all people of it):

- ``mesh_energy``: the Interact Mesh energy per frame (mesh built on the source), m^2;
- ``contact_error_cm``: ``|d_target - d_source|`` for wrist-to-object-surface distances on
  frames where that wrist is labelled +1 (the source's gap is the truth: a hand's thickness);
- ``object_penetration_mm``: deepest joint inside the object's convex collision parts;
- ``ground_penetration_mm``: deepest joint below the floor;
- ``sole_penetration_mm``: deepest corner of the agent's own foot boxes below the floor (the
  agent's geometry: a joint can clear the floor while its sole is under it);
- ``foot_skate_mm``: horizontal foot-joint displacement per stance frame (as ``data check``);
- ``limit_violation_pct``: hinge angles more than ``LIMIT_TOLERANCE_DEG`` outside the joint
  ranges, % of all hinge values (the solver's limits are penalties: a solution may rest a
  hair outside), and ``limit_excess_deg``: the largest excess;
- ``hand_overlap_mm``: for the closed hands of the 22-body agent (``hands: none``), the
  deepest overlap of each hand box with the object (:func:`~sb3_synagent.retarget.palms.
  hand_overlap`), mean over the frames the source labels that hand as touching
  (``hand_frames``), and ``hand_overlap_max_mm`` its largest on any frame: the physics meets
  this overlap (retargeting lays a touching palm ``grip_depth`` in on purpose).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import ConvexHull

from sb3_synagent.body.geoms import sole_corners
from sb3_synagent.body.skeleton import FOOT_BODIES, HAND_BODIES, joint_range_deg, parent_indices
from sb3_synagent.common.rotations import quat_conj, quat_rotate, quat_to_matrix
from sb3_synagent.motion.clip import AgentMotion, Clip
from sb3_synagent.motion.contacts import surface_distances
from sb3_synagent.motion.quality import foot_skate
from sb3_synagent.objects.asset import ObjectAsset
from sb3_synagent.retarget.mesh import InteractMesh
from sb3_synagent.retarget.palms import Solid, convex_solids, hand_overlap, signed_distance

LIMIT_TOLERANCE_DEG = 1.0


@dataclass
class RetargetQuality:
    clip: str
    method: str
    frames: int
    mesh_energy: float
    contact_error_cm: float
    contact_frames: int
    object_penetration_mm: float
    ground_penetration_mm: float
    sole_penetration_mm: float
    foot_skate_mm: float
    stance_frames: int
    limit_violation_pct: float
    limit_excess_deg: float
    fps: float | None = None
    hand_overlap_mm: float = 0.0
    hand_overlap_max_mm: float = 0.0
    hand_frames: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


def sole_lowest(agent: AgentMotion) -> float:
    """The lowest point of the soles of ``agent``'s motion on our humanoid (its foot boxes
    posed by the foot bodies' rotations), metres; ``+inf`` for a motion on another body."""
    if agent.skeleton != "synagent" or not all(n in agent.body_names for n in FOOT_BODIES):
        return float("inf")
    lowest = float("inf")
    for name, corners in sole_corners(agent.shape).items():
        k = agent.body_index(name)
        world = agent.body_pos[:, k, None] + quat_rotate(agent.body_quat[:, k, None], corners)
        lowest = min(lowest, float(world[..., 2].min()))
    return lowest


def part_planes(asset: ObjectAsset) -> list[np.ndarray]:
    """Per convex part, its face planes ``(F, 4)``: ``n . x + d <= 0`` inside (object frame)."""
    return [ConvexHull(np.asarray(part.mesh().vertices)).equations for part in asset.parts]


def penetration_depth(points: np.ndarray, planes: list[np.ndarray]) -> np.ndarray:
    """``(...,)`` depth of each point (object frame) inside the deepest part, 0 outside."""
    return np.maximum(-signed_distance(points, planes), 0.0)


def _wrist_distances(clip: Clip, points: np.ndarray) -> list[np.ndarray]:
    return [
        surface_distances(
            a.body_pos[:, [a.body_index(h) for h in HAND_BODIES]],
            clip.object_pos,
            clip.object_quat,
            points,
        )
        for a in clip.agents
    ]


def evaluate(
    candidate: Clip,
    source: Clip,
    asset: ObjectAsset,
    mesh: InteractMesh,
    mesh_source: np.ndarray,
    mesh_target: np.ndarray,
    method: str,
    fps: float | None = None,
    planes: list[np.ndarray] | None = None,
    solids: list[Solid] | None = None,
) -> RetargetQuality:
    """Figures of ``candidate`` (on our humanoid) against ``source``; ``mesh_target`` are the
    candidate's mesh vertices laid out as ``mesh_source``."""
    pts = asset.surface_points
    planes = planes if planes is not None else part_planes(asset)
    err, n_on = 0.0, 0
    for a_src, d_src, d_tgt in zip(
        source.agents, _wrist_distances(source, pts), _wrist_distances(candidate, pts)
    ):
        on = a_src.contact[:, [a_src.body_index(h) for h in HAND_BODIES]] == 1
        err += float(np.abs(d_tgt - d_src)[on].sum())
        n_on += int(on.sum())
    obj_depth, ground_depth, skate, stance, outside, total = 0.0, 0.0, 0.0, 0, 0, 0
    sole_depth = 0.0
    excess_max = 0.0
    solids = solids if solids is not None else convex_solids(asset)
    hand_sum, hand_max, hand_n = 0.0, 0.0, 0
    for a, a_src in zip(candidate.agents, source.agents):
        rel = quat_rotate(
            quat_conj(candidate.object_quat)[:, None], a.body_pos - candidate.object_pos[:, None]
        )
        obj_depth = max(obj_depth, float(penetration_depth(rel, planes).max()))
        ground_depth = max(ground_depth, float(max(0.0, -a.body_pos[..., 2].min())))
        sole_depth = max(sole_depth, float(max(0.0, -sole_lowest(a))))
        s, n = foot_skate(a.body_pos, [a.body_index(f) for f in FOOT_BODIES])
        skate += s * n
        stance += n
        if a.joint_angles is not None:
            rng = np.deg2rad(np.stack([joint_range_deg(b) for b in a.body_names[1:]]))
            ang = a.joint_angles
            excess = np.rad2deg(np.maximum(rng[..., 0] - ang, 0) + np.maximum(ang - rng[..., 1], 0))
            outside += int((excess > LIMIT_TOLERANCE_DEG).sum())
            total += ang.size
            excess_max = max(excess_max, float(excess.max()))
        if a.skeleton == "synagent":
            over = hand_overlap(
                a.body_names,
                parent_indices(tuple(a.body_names)),
                a.body_pos,
                quat_to_matrix(a.body_quat),
                a.shape,
                candidate.object_pos,
                quat_to_matrix(candidate.object_quat),
                planes,
                solids,
            )
            on = a_src.contact[:, [a_src.body_index(h) for h in HAND_BODIES]] == 1
            hand_sum += float(over[on].sum())
            hand_n += int(on.sum())
            hand_max = max(hand_max, float(over.max()))
    energy = float(mesh.frame_energy(mesh_source, mesh_target, source.n_frames).mean())
    return RetargetQuality(
        candidate.name,
        method,
        candidate.n_frames,
        energy,
        100 * err / max(n_on, 1),
        n_on,
        1000 * obj_depth,
        1000 * ground_depth,
        1000 * sole_depth,
        1000 * skate / max(stance, 1),
        stance,
        100 * outside / max(total, 1),
        excess_max,
        fps,
        1000 * hand_sum / max(hand_n, 1),
        1000 * hand_max,
        hand_n,
    )


def summarize(rows: list[RetargetQuality]) -> dict:
    """Per method: frame-weighted means (contact error over contact frames, skate over stance
    frames), worst penetrations, mean fps."""
    out = {}
    for method in sorted({r.method for r in rows}):
        rs = [r for r in rows if r.method == method]

        def mean(key: str, weight: str = "frames") -> float:
            w = np.array([getattr(r, weight) for r in rs], float)
            v = np.array([getattr(r, key) for r in rs], float)
            return float((v * w).sum() / max(w.sum(), 1))

        fps = [r.fps for r in rs if r.fps is not None]
        out[method] = {
            "clips": len(rs),
            "frames": int(sum(r.frames for r in rs)),
            "mesh_energy": mean("mesh_energy"),
            "contact_error_cm": mean("contact_error_cm", "contact_frames"),
            "object_penetration_mm_max": max(r.object_penetration_mm for r in rs),
            "object_penetration_mm_mean": mean("object_penetration_mm"),
            "ground_penetration_mm_max": max(r.ground_penetration_mm for r in rs),
            "sole_penetration_mm_max": max(r.sole_penetration_mm for r in rs),
            "foot_skate_mm": mean("foot_skate_mm", "stance_frames"),
            "limit_violation_pct": mean("limit_violation_pct"),
            "limit_excess_deg_max": max(r.limit_excess_deg for r in rs),
            "hand_overlap_mm": mean("hand_overlap_mm", "hand_frames"),
            "hand_overlap_max_mm": max(r.hand_overlap_max_mm for r in rs),
            "fps": float(np.mean(fps)) if fps else None,
        }
    return out


_COLUMNS = (
    ("mesh_energy", "mesh E", "{:.3f}"),
    ("contact_error_cm", "contact err cm", "{:.2f}"),
    ("object_penetration_mm_max", "obj pen mm (max)", "{:.1f}"),
    ("object_penetration_mm_mean", "obj pen mm (mean)", "{:.1f}"),
    ("ground_penetration_mm_max", "gnd pen mm", "{:.1f}"),
    ("sole_penetration_mm_max", "sole pen mm", "{:.1f}"),
    ("foot_skate_mm", "skate mm/fr", "{:.2f}"),
    ("limit_violation_pct", "limits %", "{:.2f}"),
    ("limit_excess_deg_max", "limit excess deg", "{:.1f}"),
    ("hand_overlap_mm", "hand overlap mm (touching)", "{:.1f}"),
    ("hand_overlap_max_mm", "hand overlap mm (max)", "{:.1f}"),
    ("fps", "frames/s", "{:.1f}"),
)


def format_summary(summary: dict) -> str:
    """One row per method (a line saying so when there is none)."""
    if not summary:
        return "no clip was retargeted: nothing to report"
    head = ["method", "clips", "frames"] + [c[1] for c in _COLUMNS]
    rows = [
        [m, str(s["clips"]), str(s["frames"])]
        + ["-" if s[k] is None else f.format(s[k]) for k, _, f in _COLUMNS]
        for m, s in summary.items()
    ]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    lines = [
        "  ".join(h.ljust(w) for h, w in zip(head, widths)),
        "  ".join("-" * w for w in widths),
    ]
    return "\n".join(lines + ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows])
