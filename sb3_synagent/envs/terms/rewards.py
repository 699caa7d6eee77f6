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

from sb3_synagent.common.schema import NonNegativeFloat
from sb3_synagent.envs.terms import kernels

#: The deviations, in the order the compiled reward reports them.
DEVIATION_NAMES = (
    "body_pos",
    "body_rot",
    "body_vel",
    "body_angvel",
    "object_pos",
    "object_rot",
    "object_vel",
    "object_angvel",
    "ig",
)
#: ``lambda_k`` per deviation when a config names none.
DEFAULT_DEVIATION = {
    "body_pos": 20.0,
    "body_rot": 2.0,
    "body_vel": 0.05,
    "body_angvel": 0.005,
    "object_pos": 20.0,
    "object_rot": 2.0,
    "object_vel": 0.1,
    "object_angvel": 0.01,
    "ig": 20.0,
}


@dataclass(frozen=True)
class RewardWeights:
    """The lambdas (the same for every object, clip and stage, as the paper insists).

    :param deviation: ``lambda_k`` per deviation name (``body_pos`` in m^2, ``body_rot`` in rad^2,
        velocities in (m/s)^2 and (rad/s)^2); names left out keep their defaults
        (:data:`DEFAULT_DEVIATION`), an unknown name is an error
    :param contact: ``lambda_c`` on the mean contact mismatch
    :param joint_vel: ``lambda_v`` on the mean absolute hinge velocity, per rad/s
    :param force: ``lambda_f`` on the largest body-object contact force, per newton
    :param trajectory: on the object's distance (m) to its target, trajectory task
    :param near_object: bodies near the object weigh more in ``body_pos``: ``exp(-k d)``
    """

    deviation: dict[str, NonNegativeFloat] = field(default_factory=lambda: dict(DEFAULT_DEVIATION))
    contact: NonNegativeFloat = 2.0
    joint_vel: NonNegativeFloat = 0.002
    force: NonNegativeFloat = 1e-4
    trajectory: NonNegativeFloat = 5.0
    near_object: NonNegativeFloat = 5.0

    def __post_init__(self):
        unknown = sorted(set(self.deviation) - set(DEVIATION_NAMES))
        if unknown:
            raise ValueError(
                f"field 'deviation.{unknown[0]}' is not a deviation (known: "
                f"{', '.join(DEVIATION_NAMES)})"
            )
        object.__setattr__(self, "deviation", {**DEFAULT_DEVIATION, **self.deviation})


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (``(..., 4)``), radians.

    From the chord between ``a`` and the nearer of ``+-b`` (``4 asin(|a -+ b| / 2)``): exact to
    rounding near zero, where ``2 acos |a . b|`` loses half its digits.
    """
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    chord = np.sqrt(np.sum((a - sign * b) ** 2, axis=-1))
    return 4 * np.arcsin(np.minimum(0.5 * chord, 1.0))


def imitation_deviations(
    sim: dict[str, np.ndarray], ref: dict[str, np.ndarray], near_object: float
) -> dict[str, np.ndarray]:
    """Every deviation ``D_k`` (each ``(N,)``) in one batch.

    Squared errors, averaged over bodies; body positions are weighted ``0.5 / B + 0.5 *
    softmax(-near_object * |ig_ref|)`` so the bodies nearest the object count most.

    :param sim: ``body_pos``, ``body_linvel``, ``body_angvel``, ``ig`` ``(N, B, 3)``,
        ``body_quat`` ``(N, B, 4)``, ``object_pos``, ``object_linvel``, ``object_angvel``
        ``(3,)``, ``object_quat`` ``(4,)``
    :param ref: the same keys for the reference step
    """
    n = sim["body_pos"].shape[0]
    body = kernels.body_deviations(
        sim["body_pos"],
        ref["body_pos"],
        sim["body_quat"],
        ref["body_quat"],
        sim["body_linvel"],
        ref["body_linvel"],
        sim["body_angvel"],
        ref["body_angvel"],
        sim["ig"],
        ref["ig"],
        near_object,
    )
    obj = kernels.object_deviations(
        sim["object_pos"],
        ref["object_pos"],
        sim["object_quat"],
        ref["object_quat"],
        sim["object_linvel"],
        ref["object_linvel"],
        sim["object_angvel"],
        ref["object_angvel"],
    )
    return {
        "body_pos": body[:, 0],
        "body_rot": body[:, 1],
        "body_vel": body[:, 2],
        "body_angvel": body[:, 3],
        "object_pos": np.full(n, obj[0]),
        "object_rot": np.full(n, obj[1]),
        "object_vel": np.full(n, obj[2]),
        "object_angvel": np.full(n, obj[3]),
        "ig": body[:, 4],
    }


def imitation_factor(dev: dict[str, np.ndarray], weights: RewardWeights) -> np.ndarray:
    """``exp(-sum_k lambda_k D_k)`` over the named deviations ``D_k`` (each ``(N,)``)."""
    total = sum(weights.deviation[k] * v for k, v in dev.items())
    return np.exp(-total)


def contact_factor(labels: np.ndarray, contact: np.ndarray, weight: float) -> np.ndarray:
    """``exp(-lambda_c * mismatch)``: the mean over bodies labelled +1 or -1 of
    ``|[label == +1] - contact|``; bodies labelled 0 are ignored.

    :param labels: ``(N, B)`` reference labels; ``contact``: ``(N, B)`` 0/1 simulated
    """
    return np.exp(-weight * kernels.contact_mismatch(labels, contact))


def energy_factor(joint_vel: np.ndarray, forces: np.ndarray, weights: RewardWeights) -> np.ndarray:
    """``exp(-lambda_v mean|qdot| - lambda_f max f)``; ``joint_vel`` ``(N, J)``, ``forces``
    ``(N, B)`` newtons."""
    mean, peak = kernels.effort(joint_vel, forces)
    return np.exp(-weights.joint_vel * mean - weights.force * peak)


def trajectory_factor(
    object_pos: np.ndarray, target: np.ndarray, weight: float, n: int
) -> np.ndarray:
    """``exp(-lambda |p_o - p_target|)``, the same for all ``n`` agents."""
    return np.full(n, np.exp(-weight * np.linalg.norm(object_pos - target)))
