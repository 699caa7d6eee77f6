"""Whole-body poses from a few targets: root, lean, ankles, wrists and hand orientations.

Legs and arms are solved analytically (two-bone IK with a pole), the spine carries the lean,
the neck keeps the gaze level, and positions come from our own FK so that positions, rotations
and hinge angles of a synthetic clip always agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.common.rotations import matrix_to_quat, rot_x, rot_y, rot_z
from sb3_synagent.motion.synthetic.ik import align, normalize, orthogonal_part, two_bone, yaw_matrix

X = np.array([1.0, 0.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])
SIDES = (("L", 1.0), ("R", -1.0))
_SPINE = ("Torso", "Spine", "Chest")


@dataclass
class BodyTargets:
    """Per-frame targets, world frame (``T`` frames; index 0 = left, 1 = right).

    :param pelvis: ``(T, 3)`` root position
    :param heading: ``(T,)`` yaw of the body's forward axis
    :param lean: ``(T,)`` forward bend of the spine, rad (spread over three joints)
    :param pelvis_pitch: ``(T,)`` forward tilt of the pelvis, rad
    :param ankles: ``(T, 2, 3)``; ``foot_yaw``: ``(T, 2)``
    :param wrists: ``(T, 2, 3)`` wrist targets
    :param fingers_dir: ``(T, 2, 3)`` where the fingers point
    :param palm_dir: ``(T, 2, 3)`` where the palm faces
    :param finger_curl: ``(T, 2)`` flexion of each finger joint, rad
    :param elbow_pole: how far the elbows point (outwards, backwards), relative to down
    """

    pelvis: np.ndarray
    heading: np.ndarray
    lean: np.ndarray
    pelvis_pitch: np.ndarray
    ankles: np.ndarray
    foot_yaw: np.ndarray
    wrists: np.ndarray
    fingers_dir: np.ndarray
    palm_dir: np.ndarray
    finger_curl: np.ndarray
    elbow_pole: tuple[float, float] = (0.6, 1.0)


def _length(skel: Skeleton, name: str) -> float:
    return float(np.linalg.norm(skel.offsets[skel.index(name)]))


def _rest_dir(skel: Skeleton, name: str) -> np.ndarray:
    return normalize(skel.offsets[skel.index(name)])


def upper_body(
    skel: Skeleton,
    pelvis: np.ndarray,
    heading: np.ndarray,
    lean: np.ndarray,
    pelvis_pitch: np.ndarray,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """World rotations and positions of the pelvis, spine, neck, head and clavicles."""
    rot: dict[str, np.ndarray] = {"Pelvis": yaw_matrix(heading) @ rot_y(pelvis_pitch)}
    pos: dict[str, np.ndarray] = {"Pelvis": pelvis}
    local = {b: rot_y(lean / 3.0) for b in _SPINE}
    local["Neck"] = rot_y(-0.45 * lean - 0.5 * pelvis_pitch)
    local["Head"] = rot_y(-0.3 * lean)
    eye = np.broadcast_to(np.eye(3), rot["Pelvis"].shape)
    for name in (
        *_SPINE,
        "Neck",
        "Head",
        "L_Thorax",
        "R_Thorax",
        "L_Shoulder",
        "R_Shoulder",
        "L_Hip",
        "R_Hip",
    ):
        parent = skel.names[skel.parents[skel.index(name)]]
        pos[name] = pos[parent] + rot[parent] @ skel.offsets[skel.index(name)]
        rot[name] = rot[parent] @ local.get(name, eye)
    return rot, pos


def hand_frame(side: float, fingers_dir: np.ndarray, palm_dir: np.ndarray) -> np.ndarray:
    """World rotation of a hand whose fingers point along ``fingers_dir``, palm facing
    ``palm_dir`` (rest: left fingers +y, right fingers -y, palms down)."""
    return align(np.array([0.0, side, 0.0]), -Z, fingers_dir, palm_dir)


def pose(skel: Skeleton, tg: BodyTargets) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``(T, B, 3)`` and world rotations ``(T, B, 3, 3)`` meeting the targets."""
    rot, pos = upper_body(skel, tg.pelvis, tg.heading, tg.lean, tg.pelvis_pitch)
    rh = yaw_matrix(tg.heading)
    fwd, left = rh[..., 0], rh[..., 1]
    for k, (s, sign) in enumerate(SIDES):
        # leg: knee over the toes
        pole = np.stack(
            [np.cos(tg.foot_yaw[:, k]), np.sin(tg.foot_yaw[:, k]), np.zeros(len(tg.foot_yaw))], -1
        )
        hip = pos[f"{s}_Hip"]
        knee, ankle = two_bone(
            hip, tg.ankles[:, k], _length(skel, f"{s}_Knee"), _length(skel, f"{s}_Ankle"), pole
        )
        rot[f"{s}_Hip"] = align(_rest_dir(skel, f"{s}_Knee"), X, knee - hip, pole)
        rot[f"{s}_Knee"] = align(_rest_dir(skel, f"{s}_Ankle"), X, ankle - knee, pole)
        rot[f"{s}_Ankle"] = yaw_matrix(tg.foot_yaw[:, k])
        rot[f"{s}_Toe"] = rot[f"{s}_Ankle"]
        # arm: elbow down, out and back
        shoulder = pos[f"{s}_Shoulder"]
        out, back = tg.elbow_pole
        # the pole must stay across the limb: hanging arms with a downward pole flip their roll
        apole = normalize(-0.3 * Z + out * sign * left - back * fwd)
        elbow, wrist = two_bone(
            shoulder,
            tg.wrists[:, k],
            _length(skel, f"{s}_Elbow"),
            _length(skel, f"{s}_Wrist"),
            apole,
        )
        u1, u2 = normalize(elbow - shoulder), normalize(wrist - elbow)
        bend = orthogonal_part(u2, u1) + 0.1 * orthogonal_part(-apole, u1)
        r_sh = align(_rest_dir(skel, f"{s}_Elbow"), X, u1, bend)
        # the forearm is the upper arm turned about its own z by the flexion: a pure hinge,
        # smooth even when the arm straightens (aligning frames there would flip the roll)
        flex = np.arccos(np.clip(np.sum(u1 * u2, axis=-1), -1.0, 1.0))
        r_fa = r_sh @ rot_z(-sign * flex)
        # the elbow only flexes (its x-y-z hinges cannot twist about the bent forearm):
        # the wrist's roll hinge takes the hand's pronation
        rot[f"{s}_Shoulder"] = r_sh
        rot[f"{s}_Elbow"] = r_fa
        rot[f"{s}_Wrist"] = hand_frame(sign, tg.fingers_dir[:, k], tg.palm_dir[:, k])
    world = np.empty((len(tg.pelvis), skel.n_bodies, 3, 3))
    for i, name in enumerate(skel.names):
        if name in rot:
            world[:, i] = rot[name]
        else:  # fingers: curl about the hand's x axis; the thumb folds about z
            parent = world[:, skel.parents[i]]
            k = 0 if name.startswith("L_") else 1
            sign = 1.0 if k == 0 else -1.0
            curl = tg.finger_curl[:, k]
            local = rot_z(-sign * 0.5 * curl) if "Thumb" in name else rot_x(-sign * curl)
            world[:, i] = parent @ local
    positions, _ = skel.forward(
        tg.pelvis, matrix_to_quat(world[:, 0]), skel.local_from_world(world)
    )
    return positions, world
