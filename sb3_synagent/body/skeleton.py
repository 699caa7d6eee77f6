"""Every name of the humanoid in one place: bodies, joints, actuators, groups, ranges.

The topology is SMPL-X's 52 bodies (22 body joints + 2 x 15 finger joints) named and ordered as
in InterMimic's data, so its files map by name. Frames follow MuJoCo and the data: z up,
x forward, y to the body's left, T-pose with palms down. Every non-root body has three hinges
``<body>_x``, ``<body>_y``, ``<body>_z`` composed intrinsically (``Rx @ Ry @ Rz``).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

HandsMode = Literal["full", "none"]

_FINGERS = ("Index", "Middle", "Pinky", "Ring", "Thumb")

#: The 52 bodies, in the order of InterMimic's data columns and its reference humanoid.
BODY_NAMES: tuple[str, ...] = (
    "Pelvis",
    "L_Hip",
    "L_Knee",
    "L_Ankle",
    "L_Toe",
    "R_Hip",
    "R_Knee",
    "R_Ankle",
    "R_Toe",
    "Torso",
    "Spine",
    "Chest",
    "Neck",
    "Head",
    "L_Thorax",
    "L_Shoulder",
    "L_Elbow",
    "L_Wrist",
    *(f"L_{f}{i}" for f in _FINGERS for i in (1, 2, 3)),
    "R_Thorax",
    "R_Shoulder",
    "R_Elbow",
    "R_Wrist",
    *(f"R_{f}{i}" for f in _FINGERS for i in (1, 2, 3)),
)

#: Parent of each body (None for the root), by name.
PARENT: dict[str, str | None] = {
    "Pelvis": None,
    "L_Hip": "Pelvis",
    "L_Knee": "L_Hip",
    "L_Ankle": "L_Knee",
    "L_Toe": "L_Ankle",
    "R_Hip": "Pelvis",
    "R_Knee": "R_Hip",
    "R_Ankle": "R_Knee",
    "R_Toe": "R_Ankle",
    "Torso": "Pelvis",
    "Spine": "Torso",
    "Chest": "Spine",
    "Neck": "Chest",
    "Head": "Neck",
    "L_Thorax": "Chest",
    "L_Shoulder": "L_Thorax",
    "L_Elbow": "L_Shoulder",
    "L_Wrist": "L_Elbow",
    "R_Thorax": "Chest",
    "R_Shoulder": "R_Thorax",
    "R_Elbow": "R_Shoulder",
    "R_Wrist": "R_Elbow",
}
for _side in "LR":
    for _f in _FINGERS:
        PARENT[f"{_side}_{_f}1"] = f"{_side}_Wrist"
        PARENT[f"{_side}_{_f}2"] = f"{_side}_{_f}1"
        PARENT[f"{_side}_{_f}3"] = f"{_side}_{_f}2"

FINGER_BODIES: tuple[str, ...] = tuple(n for n in BODY_NAMES if n[2:-1] in _FINGERS)
#: The 22 bodies of the hand-less variant (the wrist carries a rigid hand).
BODY_NAMES_NO_HANDS: tuple[str, ...] = tuple(n for n in BODY_NAMES if n not in FINGER_BODIES)

HINGE_AXES: tuple[str, ...] = ("x", "y", "z")
FOOT_BODIES: tuple[str, ...] = ("L_Ankle", "L_Toe", "R_Ankle", "R_Toe")
HAND_BODIES: tuple[str, ...] = ("L_Wrist", "R_Wrist")
ROOT_JOINT = "Pelvis"

#: PD gain groups (stiffness, damping): legs, spine, arms and neck, wrists, fingers.
GAIN_GROUPS: dict[str, tuple[float, float]] = {
    "leg": (800.0, 80.0),
    "toe": (500.0, 50.0),
    "spine": (1000.0, 100.0),
    "arm": (500.0, 50.0),
    "wrist": (300.0, 30.0),
    "finger": (100.0, 10.0),
}


def gain_group(body: str) -> str:
    """Name of the PD gain group of a non-root body."""
    core = body[2:] if body[:2] in ("L_", "R_") else body
    if body in FINGER_BODIES:
        return "finger"
    if core in ("Hip", "Knee", "Ankle"):
        return "leg"
    if core == "Toe":
        return "toe"
    if core in ("Torso", "Spine", "Chest"):
        return "spine"
    if core == "Wrist":
        return "wrist"
    return "arm"


# Joint ranges in degrees for the left side and the midline: (x, y, z) each (lo, hi).
# Mirroring across the sagittal plane (y -> -y) negates the x and z angles, so the right side is
# derived, never typed twice.
_RANGES_DEG: dict[str, tuple[tuple[float, float], ...]] = {
    "Hip": ((-45, 90), (-140, 45), (-60, 60)),
    "Knee": ((-10, 10), (-5, 155), (-15, 15)),
    "Ankle": ((-35, 35), (-55, 55), (-35, 35)),
    "Toe": ((-15, 15), (-50, 50), (-15, 15)),
    "Torso": ((-35, 35), (-35, 70), (-40, 40)),
    "Spine": ((-35, 35), (-35, 70), (-40, 40)),
    "Chest": ((-35, 35), (-35, 70), (-40, 40)),
    "Neck": ((-45, 45), (-50, 70), (-70, 70)),
    "Head": ((-40, 40), (-50, 60), (-60, 60)),
    "Thorax": ((-30, 30), (-30, 30), (-40, 30)),
    "Shoulder": ((-170, 90), (-150, 150), (-170, 100)),
    "Elbow": ((-20, 20), (-120, 120), (-160, 10)),
    # wrist: flexion (x), roll about the hand (y, standing in for forearm pronation, which the
    # elbow's hinges cannot make once bent), deviation (z)
    "Wrist": ((-80, 80), (-130, 130), (-60, 60)),
    "Finger": ((-110, 15), (-15, 15), (-25, 25)),
    "Thumb": ((-80, 80), (-80, 80), (-80, 80)),
}


def joint_range_deg(body: str) -> np.ndarray:
    """``(3, 2)`` hinge ranges (x, y, z), degrees, for a non-root body."""
    core = body[2:] if body[:2] in ("L_", "R_") else body
    if body in FINGER_BODIES:
        core = "Thumb" if "Thumb" in body else "Finger"
    if core not in _RANGES_DEG:
        raise KeyError(f"no joint range for body '{body}'")
    rng = np.array(_RANGES_DEG[core], dtype=np.float64)
    if body.startswith("R_"):
        rng[[0, 2]] = -rng[[0, 2]][:, ::-1]
    return rng


def body_names(hands: HandsMode) -> tuple[str, ...]:
    """Bodies of a variant, in data order."""
    if hands == "full":
        return BODY_NAMES
    if hands == "none":
        return BODY_NAMES_NO_HANDS
    raise ValueError(f"hands must be 'full' or 'none', got {hands!r}")


def joint_names(hands: HandsMode) -> tuple[str, ...]:
    """Hinge joint (and actuator) names of a variant, in actuation order."""
    return tuple(f"{b}_{a}" for b in body_names(hands)[1:] for a in HINGE_AXES)


def parent_indices(names: tuple[str, ...]) -> np.ndarray:
    """Parent index of each body within ``names`` (-1 for the root)."""
    index = {n: i for i, n in enumerate(names)}
    parents = [PARENT[n] for n in names]
    return np.array([-1 if p is None else index[p] for p in parents], dtype=np.int64)


def mirror_name(name: str) -> str:
    """Left/right counterpart of a body name (midline bodies map to themselves)."""
    if name.startswith("L_"):
        return "R_" + name[2:]
    if name.startswith("R_"):
        return "L_" + name[2:]
    return name
