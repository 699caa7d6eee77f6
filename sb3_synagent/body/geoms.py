"""Collision/visual geoms of each humanoid body: capsules for limbs, boxes for feet and palms.

Sizes follow the shape's offsets (segment lengths) and girth scale (radii), so masses computed
by MuJoCo from geom volume at ``DENSITY`` change with the shape as a person's would.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_synagent.body.shape import ANKLE_HEIGHT, TOE_HEIGHT
from sb3_synagent.body.skeleton import FINGER_BODIES, PARENT

DENSITY = 1000.0  # kg/m^3, close to the human body's


@dataclass(frozen=True)
class GeomSpec:
    """One MuJoCo geom in its body's frame.

    :param kind: ``capsule`` (``fromto`` + radius), ``box`` (``pos`` + half sizes) or ``sphere``
    :param size: radius (capsule, sphere) or three half sizes (box)
    """

    kind: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fromto: tuple[float, ...] | None = None


def _capsule(a: np.ndarray, b: np.ndarray, radius: float) -> GeomSpec:
    return GeomSpec("capsule", (radius,), fromto=tuple(float(v) for v in (*a, *b)))


def _children(name: str, offsets: dict[str, np.ndarray]) -> list[np.ndarray]:
    return [offsets[c] for c, p in PARENT.items() if p == name and c in offsets]


def body_geoms(
    name: str, offsets: dict[str, np.ndarray], girth: float, hand_geoms: bool
) -> list[GeomSpec]:
    """Geoms of body ``name``.

    :param offsets: rest offset per body name (for segment lengths and directions)
    :param girth: factor on radii
    :param hand_geoms: the variant has finger bodies (else the wrist carries a closed hand)
    """
    g = girth
    core = name[2:] if name[:2] in ("L_", "R_") else name
    side = 1.0 if name.startswith("L_") else -1.0
    zero = np.zeros(3)
    if name == "Pelvis":
        hip = abs(offsets["L_Hip"][1])
        return [
            _capsule(np.array([0, hip * 0.8, -0.03]), np.array([0, -hip * 0.8, -0.03]), 0.09 * g)
        ]
    if core in ("Hip", "Knee"):
        child = _children(name, offsets)[0]
        r = (0.065 if core == "Hip" else 0.05) * g
        return [_capsule(child * 0.12, child * 0.88, r)]
    if core == "Ankle":
        toe = offsets[name[:2] + "Toe"]
        heel = -0.055 * g
        half_z = 0.5 * (ANKLE_HEIGHT - 0.01)
        return [
            GeomSpec(
                "box",
                ((toe[0] - heel) / 2, 0.045 * g, half_z),
                pos=((toe[0] + heel) / 2, toe[1] * 0.5, -ANKLE_HEIGHT + half_z),
            )
        ]
    if core == "Toe":
        return [
            GeomSpec(
                "box",
                (0.028 * g, 0.045 * g, TOE_HEIGHT * 0.5),
                pos=(0.028 * g, 0.0, -TOE_HEIGHT * 0.5),
            )
        ]
    if core in ("Torso", "Spine", "Chest"):
        hip = abs(offsets["L_Hip"][1])
        width = {"Torso": hip * 0.8, "Spine": hip * 0.85, "Chest": hip * 1.0}[core]
        r = {"Torso": 0.08, "Spine": 0.085, "Chest": 0.095}[core] * g
        z = float(_children(name, offsets)[0][2]) * 0.5
        if core == "Chest":
            z = float(offsets["Neck"][2]) * 0.45
        return [_capsule(np.array([0, width, z]), np.array([0, -width, z]), r)]
    if core == "Neck":
        return [_capsule(zero, offsets["Head"] * 0.7, 0.045 * g)]
    if core == "Head":
        return [GeomSpec("sphere", (0.095 * g,), pos=(0.02, 0.0, 0.075 * g))]
    if core in ("Thorax", "Shoulder", "Elbow"):
        child = _children(name, offsets)[0]
        r = {"Thorax": 0.045, "Shoulder": 0.045, "Elbow": 0.038}[core] * g
        start = 0.25 if core == "Thorax" else 0.1
        return [_capsule(child * start, child * 0.9, r)]
    if core == "Wrist":
        if hand_geoms:
            length = abs(offsets[name[:2] + "Middle1"][1])
            return [
                GeomSpec(
                    "box",
                    (0.04 * g, 0.5 * length, 0.014 * g),
                    pos=(0.0, side * 0.5 * length, -0.004),
                )
            ]
        length = abs(offsets[name[:2] + "Middle1"][1]) + 0.07
        return [
            GeomSpec(
                "box", (0.042 * g, 0.5 * length, 0.017 * g), pos=(0.0, side * 0.5 * length, -0.004)
            )
        ]
    if name in FINGER_BODIES:
        children = _children(name, offsets)
        tip = children[0] if children else offsets[name] * 0.9
        r = (0.011 if "Thumb" in name else 0.0095) * g
        return [_capsule(zero, tip * 0.9, r)]
    raise KeyError(f"no geoms defined for body '{name}'")


def sole_corners(shape: np.ndarray | None) -> dict[str, np.ndarray]:
    """The bottom corners of each foot box, ``(4, 3)`` in its body's frame, per foot body
    (ankles and toes) of the humanoid with ``shape``: where the agent's soles really are."""
    from sb3_synagent.body.shape import girth_scale, offsets_for_shape
    from sb3_synagent.body.skeleton import BODY_NAMES

    offsets = dict(zip(BODY_NAMES, offsets_for_shape(shape)))
    g = girth_scale(shape)
    out = {}
    for name in ("L_Ankle", "R_Ankle", "L_Toe", "R_Toe"):
        (box,) = body_geoms(name, offsets, g, hand_geoms=False)
        hx, hy, hz = box.size
        cx, cy, cz = box.pos
        out[name] = np.array(
            [[cx + sx * hx, cy + sy * hy, cz - hz] for sx in (-1, 1) for sy in (-1, 1)]
        )
    return out


def sole_heights(shape: np.ndarray | None) -> dict[str, float]:
    """How high each foot body's origin (ankles and toes) stands above the floor when its
    sole lies flat on it, metres (the humanoid with ``shape``; body frames are level at rest):
    a joint any lower puts its foot box into the floor."""
    return {name: float(-c[:, 2].min()) for name, c in sole_corners(shape).items()}


def hand_box(shape: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The left closed hand's box (the 22-body variant's wrist geom): half sizes and centre in
    the wrist's frame (the right hand's: :func:`mirror_hand`)."""
    from sb3_synagent.body.shape import girth_scale, offsets_for_shape
    from sb3_synagent.body.skeleton import BODY_NAMES

    offsets = dict(zip(BODY_NAMES, offsets_for_shape(shape)))
    (box,) = body_geoms("L_Wrist", offsets, girth_scale(shape), hand_geoms=False)
    return np.array(box.size), np.abs(np.array(box.pos)) * np.array([1.0, 1.0, -1.0])


def hand_box_points(shape: np.ndarray | None, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Points on the left closed hand's box (:func:`hand_box`), in the wrist's frame: an
    ``n x n`` grid on each of its two broad faces, ``(2 n^2, 3)``, and a mask of those on the
    palm (the face at ``-z``, the side a T-posed hand faces the floor with)."""
    (hx, hy, hz), (cx, cy, cz) = hand_box(shape)
    u = np.linspace(-1.0, 1.0, n)
    faces = [[cx + a * hx, cy + b * hy, cz + side * hz] for side in (-1, 1) for a in u for b in u]
    points = np.array(faces)
    return points, points[:, 2] < cz


def mirror_hand(points: np.ndarray, side: str) -> np.ndarray:
    """:func:`hand_box_points` (made for the left hand, fingers along ``+y``) for ``side``
    (``L`` or ``R``: the right hand's fingers point along ``-y``)."""
    return points if side == "L" else points * np.array([1.0, -1.0, 1.0])
