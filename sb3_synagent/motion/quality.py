"""Kinematic quality of clips: foot skate, ground penetration, hand-surface gaps, object support.

Definitions (the same for every dataset, so synthetic and real figures compare):

- stance: a foot joint (ankles, toes) within ``STANCE_BAND`` (3 cm) of its lowest height in the
  clip, on both frames of a step; foot skate = its horizontal displacement per stance frame, mm;
- ground penetration: depth of the lowest body joint below z = 0, mm (joints, not skin);
- hand gap: distance from each wrist joint to the nearest object surface point on frames where
  that wrist is labelled +1, cm;
- object floating: frames where no body is labelled +1 yet the object's lowest surface point is
  more than ``FLOAT_TOLERANCE`` above the floor; object penetration: depth of its lowest point
  below the floor, mm.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from sb3_synagent.body.skeleton import FOOT_BODIES, HAND_BODIES
from sb3_synagent.common.rotations import quat_to_matrix
from sb3_synagent.motion.clip import Clip
from sb3_synagent.motion.contacts import surface_distances

STANCE_BAND = 0.03
FLOAT_TOLERANCE = 0.02


@dataclass
class ClipQuality:
    """Figures of one clip (worst agent for penetration, mean over agents otherwise)."""

    clip: str
    agents: int
    frames: int
    foot_skate_mm: float
    stance_frames: int
    ground_penetration_mm: float
    lowest_joint_cm: float
    hand_gap_cm: float
    contact_frames: int
    object_floating_pct: float
    object_penetration_mm: float

    def as_dict(self) -> dict:
        return asdict(self)


def foot_skate(body_pos: np.ndarray, foot_idx: list[int]) -> tuple[float, int]:
    """Mean horizontal displacement per stance frame (m) and the number of stance steps.

    :param body_pos: ``(T, B, 3)``
    """
    feet = body_pos[:, foot_idx]
    low = feet[:, :, 2].min(axis=0)
    stance = feet[:, :, 2] < low + STANCE_BAND
    both = stance[1:] & stance[:-1]
    step = np.linalg.norm(np.diff(feet[:, :, :2], axis=0), axis=-1)
    n = int(both.sum())
    return (float(step[both].mean()) if n else 0.0), n


def object_lowest_height(clip: Clip, points: np.ndarray) -> np.ndarray:
    """``(T,)`` height of the object's lowest surface point."""
    rz = quat_to_matrix(clip.object_quat)[:, 2, :]
    return (rz @ points.T).min(axis=1) + clip.object_pos[:, 2]


def clip_quality(clip: Clip, surface_points: np.ndarray) -> ClipQuality:
    """All figures for one clip, given its object's surface points (object frame)."""
    skates, stance_n, gaps, gap_n = [], 0, [], 0
    lowest = np.inf
    held = np.zeros(clip.n_frames, bool)
    for a in clip.agents:
        foot_idx = [a.body_index(b) for b in FOOT_BODIES if b in a.body_names]
        s, n = foot_skate(a.body_pos, foot_idx)
        skates.append(s * n)
        stance_n += n
        lowest = min(lowest, float(a.body_pos[:, :, 2].min()))
        hand_idx = [a.body_index(b) for b in HAND_BODIES]
        dist = surface_distances(
            a.body_pos[:, hand_idx], clip.object_pos, clip.object_quat, surface_points
        )
        on = a.contact[:, hand_idx] == 1
        gaps.append(dist[on].sum())
        gap_n += int(on.sum())
        held |= (a.contact == 1).any(axis=1)
    obj_low = object_lowest_height(clip, surface_points)
    free = ~held
    floating = free & (obj_low > FLOAT_TOLERANCE)
    return ClipQuality(
        clip=clip.name,
        agents=clip.n_agents,
        frames=clip.n_frames,
        foot_skate_mm=1000 * sum(skates) / max(stance_n, 1),
        stance_frames=stance_n,
        ground_penetration_mm=1000 * max(0.0, -lowest),
        lowest_joint_cm=100 * lowest,
        hand_gap_cm=100 * sum(gaps) / max(gap_n, 1),
        contact_frames=gap_n,
        object_floating_pct=100 * float(floating.mean()),
        object_penetration_mm=1000 * max(0.0, -float(obj_low.min())),
    )


def summarize(rows: list[ClipQuality]) -> dict:
    """Dataset-level figures, weighted by the frames each figure is defined on."""
    if not rows:
        return {}

    def weighted(key: str, weight: str) -> float:
        w = np.array([getattr(r, weight) for r in rows], float)
        v = np.array([getattr(r, key) for r in rows], float)
        return float((v * w).sum() / max(w.sum(), 1))

    return {
        "clips": len(rows),
        "frames": int(sum(r.frames for r in rows)),
        "foot_skate_mm": weighted("foot_skate_mm", "stance_frames"),
        "ground_penetration_mm_max": max(r.ground_penetration_mm for r in rows),
        "lowest_joint_cm_min": min(r.lowest_joint_cm for r in rows),
        "hand_gap_cm": weighted("hand_gap_cm", "contact_frames"),
        "object_floating_pct": weighted("object_floating_pct", "frames"),
        "object_penetration_mm_max": max(r.object_penetration_mm for r in rows),
    }


COLUMNS = (
    ("clip", "clip", "{}"),
    ("agents", "ag", "{}"),
    ("frames", "frames", "{}"),
    ("foot_skate_mm", "skate mm/fr", "{:.2f}"),
    ("ground_penetration_mm", "gnd pen mm", "{:.1f}"),
    ("lowest_joint_cm", "low jnt cm", "{:.1f}"),
    ("hand_gap_cm", "hand gap cm", "{:.1f}"),
    ("object_floating_pct", "obj float %", "{:.1f}"),
    ("object_penetration_mm", "obj pen mm", "{:.1f}"),
)


def format_table(rows: list[ClipQuality], summary: dict) -> str:
    """A plain-text table, one row per clip and a closing 'all' row."""
    head = [c[1] for c in COLUMNS]
    body = [[fmt.format(getattr(r, key)) for key, _, fmt in COLUMNS] for r in rows]
    if summary:
        body.append(
            [
                "all",
                "",
                str(summary["frames"]),
                f"{summary['foot_skate_mm']:.2f}",
                f"{summary['ground_penetration_mm_max']:.1f}",
                f"{summary['lowest_joint_cm_min']:.1f}",
                f"{summary['hand_gap_cm']:.1f}",
                f"{summary['object_floating_pct']:.1f}",
                f"{summary['object_penetration_mm_max']:.1f}",
            ]
        )
    widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in body]
    return "\n".join(lines)
