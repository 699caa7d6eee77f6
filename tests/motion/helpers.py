"""Writers of small source-format files for the importer tests (built from our own clips)."""

from __future__ import annotations

import numpy as np

from sb3_synagent.common.rotations import quat_to_xyzw


def quat_to_axis_angle(q: np.ndarray) -> np.ndarray:
    q = q * np.sign(q[..., :1] + 1e-12)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2 * np.arctan2(s, q[..., :1])
    return np.where(s > 1e-12, v / np.maximum(s, 1e-12) * angle, 0.0)


def intermimic_tensor(clip) -> np.ndarray:
    """``(T, 591)`` in InterMimic's layout from a one-agent clip on the 52-body skeleton."""
    from sb3_synagent.body.skeleton import BODY_NAMES, parent_indices
    from sb3_synagent.common.rotations import quat_conj, quat_mul

    a = clip.agents[0]
    t = clip.n_frames
    par = parent_indices(BODY_NAMES)
    local = quat_mul(quat_conj(a.body_quat[:, par[1:]]), a.body_quat[:, 1:])
    x = np.zeros((t, 591))
    x[:, 0:3] = a.body_pos[:, 0]
    x[:, 3:7] = quat_to_xyzw(a.body_quat[:, 0])
    x[:, 9:162] = quat_to_axis_angle(local).reshape(t, -1)
    x[:, 162:318] = a.body_pos.reshape(t, -1)
    x[:, 318:321] = clip.object_pos
    x[:, 321:325] = quat_to_xyzw(clip.object_quat)
    x[:, 330] = (a.contact == 1).any(axis=1)
    x[:, 331:383] = a.contact
    x[:, 383:591] = quat_to_xyzw(a.body_quat).reshape(t, -1)
    return x


def smpl_params(agent, world_from_source=np.eye(3)):
    """Root position, SMPL axis-angle pose (T, 22, 3) and rest offsets (22, 3) of an agent
    made on our skeleton, expressed as an SMPL-family source would store them."""
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.body.skeleton import BODY_NAMES
    from sb3_synagent.common.rotations import matrix_to_quat, quat_to_matrix
    from sb3_synagent.motion.importers.smpl import (
        CANONICAL_TO_SMPL,
        SMPL_BODY_JOINTS,
        SMPL_PARENTS,
    )

    c = CANONICAL_TO_SMPL
    w = world_from_source
    idx = [BODY_NAMES.index(n) for n in SMPL_BODY_JOINTS]
    rot = quat_to_matrix(agent.body_quat[:, idx])
    src = w.T @ rot @ c.T  # world rotations as the source stores them
    local = np.empty_like(src)
    local[:, 0] = src[:, 0]
    for j in range(1, 22):
        local[:, j] = np.swapaxes(src[:, SMPL_PARENTS[j]], -1, -2) @ src[:, j]
    aa = quat_to_axis_angle(matrix_to_quat(local))
    skel = Skeleton.from_shape(agent.shape, "full")
    rest = np.stack([c @ skel.offsets[BODY_NAMES.index(n)] for n in SMPL_BODY_JOINTS])
    root = agent.body_pos[:, 0] @ w  # w.T applied to row vectors
    return root, aa, rest
