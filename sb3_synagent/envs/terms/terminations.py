"""Termination rules: pure functions of arrays returning ``(N,)`` booleans (per agent).

A scene ends for every agent when any rule fires for any agent. Thresholds are InterMimic's
(the paper gives none) and are parameters of the environment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_synagent.common.schema import NonNegativeInt
from sb3_synagent.envs.terms.kernels import mean_distance


@dataclass(frozen=True)
class TerminationThresholds:
    """When an episode ends early.

    :param body_error: mean body position error, metres
    :param object_error: object position error, metres
    :param root_height: lowest allowed root height, metres
    :param hand_mismatch_frames: consecutive frames a hand labelled +1 may miss its contact
    """

    body_error: float = 0.5
    object_error: float = 0.5
    root_height: float = 0.3
    hand_mismatch_frames: NonNegativeInt = 10


def body_error_exceeded(pos: np.ndarray, ref: np.ndarray, limit: float) -> np.ndarray:
    """Mean body position error above ``limit``; ``pos``/``ref`` ``(N, B, 3)``."""
    return mean_distance(pos, ref) > limit


def object_error_exceeded(obj: np.ndarray, ref: np.ndarray, limit: float, n: int) -> np.ndarray:
    """Object off its reference by more than ``limit`` (ends the scene for all ``n``)."""
    return np.full(n, np.linalg.norm(obj - ref) > limit)


def root_too_low(root_pos: np.ndarray, limit: float) -> np.ndarray:
    """Root below ``limit``; ``root_pos`` ``(N, 3)``."""
    return root_pos[:, 2] < limit


def hand_mismatch(
    labels: np.ndarray, contact: np.ndarray, counter: np.ndarray, limit: int
) -> tuple[np.ndarray, np.ndarray]:
    """Count consecutive frames where some hand labelled +1 is not in contact.

    :param labels: ``(N, H)`` reference labels of the hand bodies; ``contact``: ``(N, H)`` 0/1
    :param counter: ``(N,)`` the running count from the previous step
    :return: the rule's ``(N,)`` verdict and the updated counter
    """
    missing = ((labels == 1) & (contact < 0.5)).any(axis=1)
    counter = np.where(missing, counter + 1, 0)
    return counter > limit, counter
