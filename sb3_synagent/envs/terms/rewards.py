"""Reward factors: R = imitation x contact x energy (the paper's product), each an ``(N,)`` array.

``imitation = exp(-sum_k lambda_k D_k)`` over named deviations ``D_k`` (body position, rotation,
velocities, object pose and velocity, interaction graph); ``contact = exp(-lambda_c * mean
mismatch over labelled bodies)``; ``energy = exp(-lambda_v mean|joint velocity| - lambda_f
max contact force)``. The trajectory task replaces them with one factor on the object's distance
to its target. Every factor and deviation is reported by name.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np



@dataclass(frozen=True)
class RewardWeights:
    """The lambdas (the same for every object, clip and stage, as the paper insists).

    :param deviation: ``lambda_k`` per deviation name (``body_pos`` in m^2, ``body_rot`` in rad^2,
        velocities in (m/s)^2 and (rad/s)^2)
    :param contact: ``lambda_c`` on the mean contact mismatch
    :param joint_vel: ``lambda_v`` on the mean absolute hinge velocity, per rad/s
    :param force: ``lambda_f`` on the largest body-object contact force, per newton
    :param trajectory: on the object's distance (m) to its target, trajectory task
    :param near_object: bodies near the object weigh more in ``body_pos``: ``exp(-k d)``
    """

    deviation: dict[str, float] = field(default_factory=lambda: {
        "body_pos": 20.0, "body_rot": 2.0, "body_vel": 0.05, "body_angvel": 0.005,
        "object_pos": 20.0, "object_rot": 2.0, "object_vel": 0.1, "object_angvel": 0.01,
        "ig": 20.0,
    })
    contact: float = 2.0
    joint_vel: float = 0.002
    force: float = 1e-4
    trajectory: float = 5.0
    near_object: float = 5.0


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (``(..., 4)``), radians.

    From the chord between ``a`` and the nearer of ``+-b`` (``4 asin(|a -+ b| / 2)``): exact to
    rounding near zero, where ``2 acos |a . b|`` loses half its digits.
    """
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    chord = np.sqrt(np.sum((a - sign * b) ** 2, axis=-1))
    return 4 * np.arcsin(np.minimum(0.5 * chord, 1.0))


DEVIATIONS = ("body_pos", "body_rot", "body_vel", "body_angvel", "object_pos", "object_rot",
              "object_vel", "object_angvel", "ig")


def imitation_deviations(sim: dict[str, np.ndarray], ref: dict[str, np.ndarray],
                         near_object: float) -> dict[str, np.ndarray]:
    """Every deviation ``D_k`` (each ``(N,)``) in one batch.

    Squared errors, averaged over bodies; body positions are weighted ``0.5 / B + 0.5 *
    softmax(-near_object * |ig_ref|)`` so the bodies nearest the object count most.

    :param sim: ``body_pos``, ``body_linvel``, ``body_angvel``, ``ig`` ``(N, B, 3)``,
        ``body_quat`` ``(N, B, 4)``, ``object_pos``, ``object_linvel``, ``object_angvel``
        ``(3,)``, ``object_quat`` ``(4,)``
    :param ref: the same keys for the reference step
    """
    n, b = sim["body_pos"].shape[:2]
    diff = np.empty((4, n, b, 3))
    for i, k in enumerate(("body_pos", "body_linvel", "body_angvel", "ig")):
        np.subtract(sim[k], ref[k], out=diff[i])
    sq = np.einsum("knbi,knbi->knb", diff, diff)  # (4, N, B)
    near = np.exp(-near_object * np.sqrt(np.einsum("nbi,nbi->nb", ref["ig"], ref["ig"])))
    w = 0.5 / b + 0.5 * near / near.sum(axis=1, keepdims=True)
    quats = np.empty((2, n, b + 1, 4))
    quats[0, :, :b], quats[0, :, b] = sim["body_quat"], sim["object_quat"]
    quats[1, :, :b], quats[1, :, b] = ref["body_quat"], ref["object_quat"]
    ang2 = quat_angle(quats[0], quats[1]) ** 2  # (N, B + 1)
    odiff = np.empty((3, 3))
    for i, k in enumerate(("object_pos", "object_linvel", "object_angvel")):
        np.subtract(sim[k], ref[k], out=odiff[i])
    osq = np.einsum("ki,ki->k", odiff, odiff)
    means = sq[1:].sum(axis=-1) / b
    return {"body_pos": np.einsum("nb,nb->n", w, sq[0]), "body_rot": ang2[:, :b].sum(1) / b,
            "body_vel": means[0], "body_angvel": means[1],
            "object_pos": np.full(n, osq[0]), "object_rot": ang2[:, b],
            "object_vel": np.full(n, osq[1]), "object_angvel": np.full(n, osq[2]),
            "ig": means[2]}


def imitation_factor(dev: dict[str, np.ndarray], weights: RewardWeights) -> np.ndarray:
    """``exp(-sum_k lambda_k D_k)`` over the named deviations ``D_k`` (each ``(N,)``)."""
    total = sum(weights.deviation[k] * v for k, v in dev.items())
    return np.exp(-total)


def contact_factor(labels: np.ndarray, contact: np.ndarray, weight: float) -> np.ndarray:
    """``exp(-lambda_c * mismatch)``: the mean over bodies labelled +1 or -1 of
    ``|[label == +1] - contact|``; bodies labelled 0 are ignored.

    :param labels: ``(N, B)`` reference labels; ``contact``: ``(N, B)`` 0/1 simulated
    """
    care = labels != 0
    miss = np.abs((labels == 1).astype(float) - contact) * care
    return np.exp(-weight * miss.sum(axis=1) / np.maximum(care.sum(axis=1), 1))


def energy_factor(joint_vel: np.ndarray, forces: np.ndarray, weights: RewardWeights
                  ) -> np.ndarray:
    """``exp(-lambda_v mean|qdot| - lambda_f max f)``; ``joint_vel`` ``(N, J)``, ``forces``
    ``(N, B)`` newtons."""
    return np.exp(-weights.joint_vel * np.abs(joint_vel).mean(axis=1)
                  - weights.force * forces.max(axis=1))


def trajectory_factor(object_pos: np.ndarray, target: np.ndarray, weight: float, n: int
                      ) -> np.ndarray:
    """``exp(-lambda |p_o - p_target|)``, the same for all ``n`` agents."""
    return np.full(n, np.exp(-weight * np.linalg.norm(object_pos - target)))
