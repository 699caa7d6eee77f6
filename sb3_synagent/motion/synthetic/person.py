"""Turn a person's high-level track (where to walk, when to hold what) into a body motion.

A :class:`PersonTrack` says, per frame, where the person's locomotion root is, where they face
and how firmly they hold their two grasp points on the object. :func:`realize` picks the posture
(squat depth and lean) needed to reach, plans footsteps, keeps the legs within reach of the feet
and solves the whole body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_synagent.body.humanoid import standing_height
from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.motion.synthetic.gait import GaitParams, plan_feet
from sb3_synagent.motion.synthetic.ik import (
    normalize,
    orthogonal_part,
    smooth_lower,
    smooth_upper,
    yaw_matrix,
)
from sb3_synagent.motion.synthetic.posing import SIDES, BodyTargets, pose, upper_body

Z = np.array([0.0, 0.0, 1.0])
ARM_MARGIN = 0.95  # fraction of the arm's length a target may be from the shoulder
LEG_MARGIN = 0.985
PALM_OFFSET = 0.026  # wrist joint above the surface the palm rests on
PALM_REACH = 0.05  # palm centre ahead of the wrist joint along the fingers
REACH_TOLERANCE = 0.02  # a held hand may end this far from its target


@dataclass
class Grasp:
    """Where one hand holds the object, in the object's frame.

    :param point: ``(3,)`` surface point under the palm
    :param normal: ``(3,)`` outward surface normal there
    :param fingers: ``(3,)`` direction the fingers point, tangent to the surface
    """

    point: np.ndarray
    normal: np.ndarray
    fingers: np.ndarray


@dataclass
class PersonTrack:
    """One person's plan, ``T`` frames.

    :param loco_xy: ``(T, 2)`` locomotion root on the ground
    :param heading: ``(T,)`` facing direction
    :param hold: ``(T,)`` in [0, 1], 0 = hands at rest, 1 = hands on the grasps
    :param grasps: left and right :class:`Grasp`
    :param elbow_pole: (outwards, backwards) pull of the elbows: a side grasp keeps the elbows
        out of the object's way, a grasp in front of the body lets them hang back
    """

    loco_xy: np.ndarray
    heading: np.ndarray
    hold: np.ndarray
    grasps: tuple[Grasp, Grasp]
    elbow_pole: tuple[float, float] = (0.6, 1.0)


@dataclass(frozen=True)
class Posture:
    """The squat-and-lean path: ``lam`` = 0 stands, 1 is the deepest reach."""

    drop: float = 0.5
    back: float = 0.1
    pitch: float = 0.35
    lean: float = 1.15

    def __call__(self, lam: np.ndarray) -> tuple[np.ndarray, ...]:
        return self.drop * lam, self.back * lam, self.pitch * lam, self.lean * lam


def _hand_targets(skel, track, obj_pos, obj_rot, shoulders_rest, rh):
    """Wrist positions, finger and palm directions blended between rest and grasp."""
    n = len(track.hold)
    w = track.hold[:, None]
    wrists = np.zeros((n, 2, 3))
    fingers = np.zeros((n, 2, 3))
    palms = np.zeros((n, 2, 3))
    fwd, left = rh[..., 0], rh[..., 1]
    arm = np.linalg.norm(skel.offsets[skel.index("L_Elbow")]) + np.linalg.norm(
        skel.offsets[skel.index("L_Wrist")]
    )
    for k, (_, sign) in enumerate(SIDES):
        g = track.grasps[k]
        point = obj_pos + obj_rot @ g.point
        normal = obj_rot @ g.normal
        fdir = obj_rot @ g.fingers
        grasp_wrist = point + PALM_OFFSET * normal - PALM_REACH * fdir
        # come in from outside the object: rest -> 8 cm off the surface -> onto it
        pre_wrist = grasp_wrist + 0.08 * normal
        rest_wrist = shoulders_rest[k] - 0.93 * arm * Z + 0.05 * sign * left + 0.03 * fwd
        rest_fingers = normalize(-Z + 0.2 * fwd)
        a = np.clip(w / 0.7, 0.0, 1.0)
        b = np.clip((w - 0.7) / 0.3, 0.0, 1.0)
        wrists[:, k] = (1 - a) * rest_wrist + a * ((1 - b) * pre_wrist + b * grasp_wrist)
        fingers[:, k] = normalize((1 - w) * rest_fingers + w * fdir)
        palms[:, k] = normalize((1 - w) * (-sign * left) + w * (-normal) + 1e-6 * fwd)
    return wrists, fingers, palms


def realize(
    skel: Skeleton,
    track: PersonTrack,
    obj_pos: np.ndarray,
    obj_rot: np.ndarray,
    fps: float,
    gait: GaitParams | None = None,
    posture: Posture | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Body positions ``(T, B, 3)`` and world rotations ``(T, B, 3, 3)`` for a track."""
    posture = posture or Posture()
    n = len(track.heading)
    z_stand = standing_height(skel) - 0.01
    ankles, foot_yaw, _ = plan_feet(track.loco_xy, track.heading, fps, gait)
    rh = yaw_matrix(track.heading)
    loco = np.concatenate([track.loco_xy, np.full((n, 1), z_stand)], axis=1)
    leg = np.linalg.norm(skel.offsets[skel.index("L_Knee")]) + np.linalg.norm(
        skel.offsets[skel.index("L_Ankle")]
    )
    hip_drop = -skel.offsets[skel.index("L_Hip")][2]

    def leg_cap(pelvis_xy: np.ndarray) -> np.ndarray:
        caps = []
        for k, (s, _) in enumerate(SIDES):
            hip_xy = pelvis_xy + (rh @ skel.offsets[skel.index(f"{s}_Hip")])[:, :2]
            rho = np.linalg.norm(hip_xy - ankles[:, k, :2], axis=1)
            caps.append(
                ankles[:, k, 2]
                + np.sqrt(np.maximum((LEG_MARGIN * leg) ** 2 - rho**2, 0.0))
                + hip_drop
            )
        return np.minimum(*caps)

    zero = np.zeros(n)
    _, pos_rest = upper_body(skel, loco, track.heading, zero, zero)
    shoulders_rest = (pos_rest["L_Shoulder"], pos_rest["R_Shoulder"])
    wrists, fingers, palms = _hand_targets(skel, track, obj_pos, obj_rot, shoulders_rest, rh)
    arm = np.linalg.norm(skel.offsets[skel.index("L_Elbow")]) + np.linalg.norm(
        skel.offsets[skel.index("L_Wrist")]
    )
    cap0 = leg_cap(track.loco_xy)

    leg_ratio = leg / 0.775  # the posture path is written for the template's legs

    def pelvis_for(lam: np.ndarray) -> tuple[np.ndarray, ...]:
        drop, back, pitch, lean = posture(lam)
        drop, back = drop * leg_ratio, back * leg_ratio
        xy = track.loco_xy - back[:, None] * rh[:, :2, 0]
        z = np.minimum(z_stand - drop, cap0)
        return np.concatenate([xy, z[:, None]], axis=1), pitch, lean

    def reachable(lam: np.ndarray) -> np.ndarray:
        pelvis, pitch, lean = pelvis_for(lam)
        _, p = upper_body(skel, pelvis, track.heading, lean, pitch)
        ok = np.ones(n, bool)
        for k, (s, _) in enumerate(SIDES):
            ok &= np.linalg.norm(wrists[:, k] - p[f"{s}_Shoulder"], axis=1) <= ARM_MARGIN * arm
        return ok

    lo, hi = np.zeros(n), np.ones(n)
    ok0 = reachable(lo)
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        ok = reachable(mid)
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid)
    lam = np.where(ok0, 0.0, hi)
    lam = np.clip(smooth_upper(lam, int(0.5 * fps)), 0.0, 1.0)
    pelvis, pitch, lean = pelvis_for(lam)
    pelvis[:, 2] = smooth_lower(np.minimum(pelvis[:, 2], leg_cap(pelvis[:, :2])), int(0.3 * fps))
    curl = 0.15 * track.hold + 0.35 * (1 - track.hold)
    targets = BodyTargets(
        pelvis,
        track.heading,
        lean,
        pitch,
        ankles,
        foot_yaw,
        wrists,
        fingers,
        palms,
        np.stack([curl, curl], axis=1),
        track.elbow_pole,
    )
    pos, rot = pose(skel, targets)
    held = track.hold > 0.999
    hands = [skel.index("L_Wrist"), skel.index("R_Wrist")]
    miss = np.linalg.norm(pos[:, hands] - wrists, axis=-1)[held]
    if miss.size and miss.max() > REACH_TOLERANCE:
        raise ValueError(
            f"the hands stay {miss.max():.2f} m short of their grasps: out of reach for this body"
        )
    return pos, rot


def _grasp_at(query: np.ndarray, closest, forward: np.ndarray) -> Grasp:
    point, normal = closest(query[None])
    fingers = normalize(orthogonal_part(forward - 0.6 * Z, normal[0]) + 1e-6 * forward)
    return Grasp(point[0], normal[0], fingers)


def side_grasps(
    points: np.ndarray, closest, lateral: np.ndarray, forward: np.ndarray
) -> tuple[Grasp, Grasp]:
    """Left and right hands on the faces farthest along ``+lateral`` and ``-lateral``.

    :param points: ``(P, 3)`` surface samples, object frame
    :param closest: callable: query points -> (closest surface points, outward normals)
    :param lateral: unit vector (object frame) to the person's left
    :param forward: unit vector (object frame) the person faces
    """
    out = []
    for sign in (1.0, -1.0):
        proj = points @ (sign * lateral)
        face = points[proj >= proj.max() - 0.02]
        centre = face.mean(axis=0)
        # hold the side nearer the body: short arms carry deep boxes by their back half
        back = max(0.0, float(centre @ forward - (face @ forward).min()) - 0.1)
        out.append(_grasp_at(centre + 0.1 * sign * lateral - back * forward, closest, forward))
    return out[0], out[1]


def end_grasps(
    points: np.ndarray, closest, lateral: np.ndarray, forward: np.ndarray, spread: float
) -> tuple[Grasp, Grasp]:
    """Both hands on the face nearest the person (the end of a long object), ``spread`` apart
    to each side of its centre."""
    proj = points @ (-forward)
    face = points[proj >= proj.max() - 0.02]
    centre = face.mean(axis=0)
    half = min(spread, 0.45 * float(np.ptp(face @ lateral)) if len(face) > 1 else spread)
    left, right = (
        _grasp_at(centre + sign * half * lateral - 0.1 * forward, closest, forward)
        for sign in (1.0, -1.0)
    )
    return left, right
