"""The licence-free body template and its 10-dimensional shape space.

The template is an adult of about 1.70 m built from textbook anthropometric proportions (no SMPL
files). A shape vector ``beta`` of 10 numbers scales groups of segments linearly; one unit is
``SHAPE_STEP`` (5 %) of that group, so ``beta`` in [-3, 3] spans short to tall, narrow to broad.
The mapping is affine in ``beta`` so the differentiable bridge body can reuse it unchanged.
"""

from __future__ import annotations

import numpy as np

from sb3_synagent.body.skeleton import BODY_NAMES, FINGER_BODIES

SHAPE_DIM = 10
SHAPE_STEP = 0.05
SHAPE_COMPONENTS: tuple[str, ...] = (
    "stature",
    "leg_length",
    "torso_length",
    "arm_length",
    "shoulder_width",
    "hip_width",
    "girth",
    "hand_size",
    "foot_length",
    "head_size",
)

# Rest offsets of each body from its parent in the T-pose, metres, left side and midline.
_LEFT_OFFSETS: dict[str, tuple[float, float, float]] = {
    "Pelvis": (0.0, 0.0, 0.0),
    "L_Hip": (-0.005, 0.085, -0.085),
    "L_Knee": (0.0, 0.0, -0.385),
    "L_Ankle": (-0.005, 0.0, -0.39),
    "L_Toe": (0.125, 0.0, -0.055),
    "Torso": (-0.02, 0.0, 0.11),
    "Spine": (0.0, 0.0, 0.125),
    "Chest": (0.02, 0.0, 0.06),
    "Neck": (-0.03, 0.0, 0.21),
    "Head": (0.02, 0.0, 0.125),
    "L_Thorax": (-0.025, 0.065, 0.125),
    "L_Shoulder": (-0.01, 0.11, 0.045),
    "L_Elbow": (0.0, 0.27, 0.0),
    "L_Wrist": (0.0, 0.25, 0.0),
    "L_Index1": (0.022, 0.095, -0.005),
    "L_Index2": (0.0, 0.035, 0.0),
    "L_Index3": (0.0, 0.025, 0.0),
    "L_Middle1": (0.0, 0.1, -0.005),
    "L_Middle2": (0.0, 0.038, 0.0),
    "L_Middle3": (0.0, 0.027, 0.0),
    "L_Pinky1": (-0.04, 0.085, -0.005),
    "L_Pinky2": (0.0, 0.025, 0.0),
    "L_Pinky3": (0.0, 0.02, 0.0),
    "L_Ring1": (-0.02, 0.095, -0.005),
    "L_Ring2": (0.0, 0.035, 0.0),
    "L_Ring3": (0.0, 0.025, 0.0),
    "L_Thumb1": (0.025, 0.025, -0.015),
    "L_Thumb2": (0.022, 0.025, 0.0),
    "L_Thumb3": (0.015, 0.022, 0.0),
}

#: Ankle height above the sole and sole half-thickness: feet are flat boxes (a tilted capsule
#: foot stands on a line and falls).
ANKLE_HEIGHT = 0.075
TOE_HEIGHT = 0.02


def template_offsets() -> np.ndarray:
    """``(52, 3)`` rest offsets of the template, in :data:`BODY_NAMES` order."""
    out = np.zeros((len(BODY_NAMES), 3))
    for i, name in enumerate(BODY_NAMES):
        if name.startswith("R_"):
            x, y, z = _LEFT_OFFSETS["L_" + name[2:]]
            out[i] = (x, -y, z)
        else:
            out[i] = _LEFT_OFFSETS[name]
    return out


def _group_masks() -> dict[str, np.ndarray]:
    """Per-component ``(52, 3)`` masks saying which offset coordinates a component scales."""
    n = len(BODY_NAMES)
    idx = {b: i for i, b in enumerate(BODY_NAMES)}
    masks = {c: np.zeros((n, 3)) for c in SHAPE_COMPONENTS}
    masks["stature"][:] = 1.0
    for side in "LR":
        # the toe joint's height above the sole is fixed by the flat-foot geometry
        masks["stature"][idx[f"{side}_Toe"], 2] = 0.0
        for b in ("Knee", "Ankle"):
            masks["leg_length"][idx[f"{side}_{b}"], 2] = 1.0
        masks["hip_width"][idx[f"{side}_Hip"], 1] = 1.0
        masks["shoulder_width"][idx[f"{side}_Thorax"], 1] = 1.0
        masks["shoulder_width"][idx[f"{side}_Shoulder"], 1] = 1.0
        for b in ("Elbow", "Wrist"):
            masks["arm_length"][idx[f"{side}_{b}"], 1] = 1.0
        masks["foot_length"][idx[f"{side}_Toe"], 0] = 1.0
    for b in ("Torso", "Spine", "Chest", "Neck"):
        masks["torso_length"][idx[b], 2] = 1.0
    masks["head_size"][idx["Head"], :] = 1.0
    for b in FINGER_BODIES:
        masks["hand_size"][idx[b], :] = 1.0
    return masks


_MASKS = _group_masks()
#: ``(10, 52, 3)``: d offset_scale / d beta. Offsets are ``T * (1 + beta @ SHAPE_BASIS)``.
SHAPE_BASIS: np.ndarray = SHAPE_STEP * np.stack([_MASKS[c] for c in SHAPE_COMPONENTS])


def check_shape(beta: np.ndarray | None) -> np.ndarray:
    """A validated ``(10,)`` float shape vector (zeros for ``None``)."""
    if beta is None:
        return np.zeros(SHAPE_DIM)
    beta = np.asarray(beta, dtype=np.float64).reshape(-1)
    if beta.shape != (SHAPE_DIM,):
        raise ValueError(f"shape vector must have {SHAPE_DIM} entries, got {beta.shape[0]}")
    if not np.all(np.isfinite(beta)) or np.any(np.abs(beta) > 6):
        raise ValueError(f"shape vector out of range [-6, 6] or not finite: {beta}")
    return beta


def offsets_for_shape(beta: np.ndarray | None) -> np.ndarray:
    """``(52, 3)`` rest offsets of the body with shape ``beta``."""
    beta = check_shape(beta)
    return template_offsets() * (1.0 + np.tensordot(beta, SHAPE_BASIS, axes=1))


def girth_scale(beta: np.ndarray | None) -> float:
    """Factor on limb radii and widths (stature and girth components)."""
    beta = check_shape(beta)
    return float((1.0 + SHAPE_STEP * beta[0]) * (1.0 + SHAPE_STEP * beta[6]))


def component_scale(beta: np.ndarray | None, component: str) -> float:
    """Scale factor of one named shape component combined with stature."""
    beta = check_shape(beta)
    k = SHAPE_COMPONENTS.index(component)
    stature = 1.0 + SHAPE_STEP * beta[0]
    return float(stature if k == 0 else stature * (1.0 + SHAPE_STEP * beta[k]))
