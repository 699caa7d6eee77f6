"""Length units of imported motion, and a physical plausibility check.

Our clips are in metres. A source in centimetres or millimetres imports without any error of
format (the numbers are merely 100 or 1000 times too large), so every importer checks what the
numbers mean: how tall each person stands, where the floor is, and how fast the root moves.
A clip that fails names the file, the figure and, when a unit explains it, the flag to pass.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from sb3_synagent.motion.clip import Clip, MotionFormatError

#: metres per unit
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
#: a person's joint extent (highest minus lowest joint, median over frames), metres
STATURE = (0.3, 2.6)
#: the lowest joint of a clip, metres from the floor
FLOOR = (-0.5, 1.5)
#: the root's speed, 99th percentile over frames, metres per second
MAX_SPEED = 12.0


def scale_clip(clip: Clip, metres_per_unit: float) -> Clip:
    """``clip`` with every position multiplied by ``metres_per_unit``."""
    if metres_per_unit == 1.0:
        return clip
    agents = [replace(a, body_pos=a.body_pos * metres_per_unit) for a in clip.agents]
    return replace(clip, agents=agents, object_pos=clip.object_pos * metres_per_unit)


def _unit_hint(stature: float) -> str:
    for unit, factor in (("mm", 0.001), ("cm", 0.01)):
        if STATURE[0] <= stature * factor <= STATURE[1]:
            return (
                f": looks like {'millimetres' if unit == 'mm' else 'centimetres'}, pass "
                f"--unit {unit}"
            )
    return ""


def check_plausible(clip: Clip, source: str | Path) -> None:
    """Raise :class:`MotionFormatError` when ``clip`` is not a person moving on a floor in
    metres: each person's stature (joint extent), the lowest joint and the root's speed."""
    lowest = min(float(a.body_pos[..., 2].min()) for a in clip.agents)
    for i, agent in enumerate(clip.agents):
        z = agent.body_pos[..., 2]
        stature = float(np.median(z.max(axis=1) - z.min(axis=1)))
        if not STATURE[0] <= stature <= STATURE[1]:
            raise MotionFormatError(
                source,
                f"agents[{i}].body_pos",
                f"the person spans {stature:.3g} (highest minus lowest "
                f"joint), not a human's {STATURE[0]}-{STATURE[1]} m" + _unit_hint(stature),
            )
        if agent.n_frames > 1:
            speed = np.linalg.norm(np.diff(agent.body_pos[:, 0], axis=0), axis=-1) * clip.fps
            fast = float(np.percentile(speed, 99))
            if fast > MAX_SPEED:
                raise MotionFormatError(
                    source,
                    f"agents[{i}].body_pos",
                    f"the root moves at {fast:.3g} m/s (99th percentile), "
                    f"faster than {MAX_SPEED} m/s: wrong unit or frame "
                    "rate (--unit, --fps)?",
                )
    if not FLOOR[0] <= lowest <= FLOOR[1]:
        raise MotionFormatError(
            source,
            "body_pos",
            f"the lowest joint is at {lowest:.3g} m, "
            f"not near a floor at z = 0 ({FLOOR[0]} to {FLOOR[1]} m): "
            "wrong up axis or unit?",
        )
