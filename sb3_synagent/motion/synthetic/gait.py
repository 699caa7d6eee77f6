"""Footsteps from a root trajectory: a foot stays planted until the root has moved away from it.

Direction-agnostic (forwards, backwards, sideways, turning on the spot), so the same planner
serves a person walking up to an object and one walking backwards at the front of a carried
table. Stance feet are exactly still; swing feet follow a minimum-jerk arc.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_synagent.body.shape import ANKLE_HEIGHT
from sb3_synagent.motion.synthetic.ik import min_jerk


@dataclass(frozen=True)
class GaitParams:
    """Stepping rules.

    :param half_width: lateral offset of each ankle from the root line, metres
    :param swing_time: seconds a foot is in the air
    :param double_support: seconds both feet stay down between steps
    :param trigger: distance (m) from its nominal spot that makes a foot step while walking
    :param settle: the same when the root is still (feet tidy up under the body)
    :param yaw_trigger: heading error (rad) that makes a foot step
    :param lead: seconds ahead of the swing's end the landing spot is aimed at
    :param clearance: peak swing height of the ankle above its stance height, metres
    """

    half_width: float = 0.095
    swing_time: float = 0.4
    double_support: float = 0.1
    trigger: float = 0.1
    settle: float = 0.03
    yaw_trigger: float = 0.3
    lead: float = 0.25
    clearance: float = 0.08


def _wrap(a: np.ndarray | float) -> np.ndarray | float:
    return (a + np.pi) % (2 * np.pi) - np.pi


def plan_feet(
    root_xy: np.ndarray, heading: np.ndarray, fps: float, params: GaitParams | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ankle trajectories for a root path.

    :param root_xy: ``(T, 2)`` locomotion root on the ground plane
    :param heading: ``(T,)`` body heading (yaw of the body x axis)
    :return: ankle positions ``(T, 2, 3)`` (left, right), foot yaw ``(T, 2)``, swing mask
        ``(T, 2)``
    """
    p = params or GaitParams()
    n = len(root_xy)
    side = np.array([1.0, -1.0])

    def nominal(t: int, f: int) -> np.ndarray:
        c, s = np.cos(heading[t]), np.sin(heading[t])
        return root_xy[t] + side[f] * p.half_width * np.array([-s, c])

    n_swing = max(2, int(round(p.swing_time * fps)))
    n_ds = max(1, int(round(p.double_support * fps)))
    n_lead = int(round(p.lead * fps))
    speed = np.r_[0.0, np.linalg.norm(np.diff(root_xy, axis=0), axis=1) * fps]
    planted = [nominal(0, 0), nominal(0, 1)]
    planted_yaw = [float(heading[0])] * 2
    pos = np.zeros((n, 2, 3))
    yaw = np.zeros((n, 2))
    swing_mask = np.zeros((n, 2), bool)
    swing: tuple | None = None
    last_land = -n_ds
    for t in range(n):
        if swing is not None and t >= swing[2]:
            f, _, _, _, to_xy, _, to_yaw = swing
            planted[f], planted_yaw[f] = to_xy, to_yaw
            swing, last_land = None, t
        if swing is None and t - last_land >= n_ds and t + n_swing < n:
            look = min(t + n_swing + n_lead, n - 1)
            err = [np.linalg.norm(planted[f] - nominal(look, f)) for f in range(2)]
            yerr = [abs(_wrap(planted_yaw[f] - heading[look])) for f in range(2)]
            threshold = p.trigger if max(speed[t], speed[look]) > 0.05 else p.settle
            trigger = (threshold, p.yaw_trigger)
            score = [max(err[f] / trigger[0], yerr[f] / trigger[1]) for f in range(2)]  # type: ignore[operator]
            f = int(np.argmax(score))
            if score[f] > 1.0:
                swing = (
                    f,
                    t,
                    t + n_swing,
                    planted[f],
                    nominal(look, f),
                    planted_yaw[f],
                    planted_yaw[f] + _wrap(heading[look] - planted_yaw[f]),
                )
        for f in range(2):
            if swing is not None and swing[0] == f:
                _, t0, _, from_xy, to_xy, from_yaw, to_yaw = swing
                s = (t - t0) / n_swing
                b = min_jerk(np.array(s))
                pos[t, f, :2] = from_xy + (to_xy - from_xy) * b
                pos[t, f, 2] = ANKLE_HEIGHT + p.clearance * np.sin(np.pi * s)
                yaw[t, f] = from_yaw + (to_yaw - from_yaw) * b
                swing_mask[t, f] = t > t0
            else:
                pos[t, f, :2] = planted[f]
                pos[t, f, 2] = ANKLE_HEIGHT
                yaw[t, f] = planted_yaw[f]
    return pos, yaw, swing_mask
