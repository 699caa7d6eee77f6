"""Commanded paths drawn at random, for training a student along paths that are not its clips'.

Stage III's student is told only where the object must go; the clips give it one path each,
the one their people walked. :class:`CommandPaths` draws others from the same starts (the
issue's "commanded paths around the clips' own"): a line at an angle to the carriers' heading,
sometimes followed by a turn, walked from rest at a drawn speed and held at its end, the way
``synagent eval control`` commands a path (``ahead:`` specs of :mod:`~sb3_synagent.motion.paths`).
The scene (``EnvConfig.command_paths``) walks such a path instead of the clip's own object path
in a share of its frame-0 episodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_synagent.common.schema import NonNegativeFloat, PositiveFloat, Probability
from sb3_synagent.motion.paths import Route, check_pace


@dataclass(frozen=True)
class CommandPaths:
    """Which paths are drawn, and how often.

    :param prob: the share of frame-0 episodes that walk a drawn path instead of the clip's
    :param length: (shortest, longest) metres of the first straight stretch
    :param angle: its direction, up to this many degrees either side of the carriers' heading
    :param turn_prob: the share of drawn paths that turn after it
    :param turn: (smallest, largest) degrees of that turn, either way
    :param radius: metres, the turn's radius
    :param out: metres walked on after the turn
    :param speed: (slowest, fastest) m/s the path is walked at
    :param accel: m/s^2 from rest up to that speed (0: at that speed from the first step)
    :param hold: seconds the path's end is held
    """

    prob: Probability = 0.5
    length: tuple[PositiveFloat, PositiveFloat] = (0.5, 2.0)
    angle: NonNegativeFloat = 45.0
    turn_prob: Probability = 0.25
    turn: tuple[NonNegativeFloat, NonNegativeFloat] = (45.0, 90.0)
    radius: PositiveFloat = 1.0
    out: NonNegativeFloat = 1.0
    speed: tuple[PositiveFloat, PositiveFloat] = (0.4, 0.6)
    accel: NonNegativeFloat = 0.27
    hold: NonNegativeFloat = 1.0

    def __post_init__(self):
        for name in ("length", "turn", "speed"):
            low, high = getattr(self, name)
            if low > high:
                raise ValueError(f"command_paths.{name}: ({low:g}, {high:g}) is not (low, high)")
        if self.angle > 180 or self.turn[1] > 180:
            raise ValueError(
                f"command_paths: angle {self.angle:g} and turn up to {self.turn[1]:g} degrees; "
                "at most 180 either way"
            )
        check_pace(self.speed[1], self.hold, self.accel)
        check_pace(self.speed[0], self.hold, self.accel)
        try:  # the shortest path drawn is a route of its own
            Route(self.length[0], 0.0, self.radius, 0.0)
        except ValueError as exc:
            raise ValueError(f"command_paths.length: {exc}") from None

    def draw(self, rng: np.random.Generator) -> tuple[np.ndarray, float, str]:
        """One path: ``(K, 2)`` way-points relative to the object's start, x along the
        carriers' heading; the speed to walk it at (m/s); a name for logs (its ``route:``
        spec, its angle to the heading and its speed)."""
        length = float(rng.uniform(*self.length))
        heading = float(rng.uniform(-self.angle, self.angle))
        turns = bool(rng.random() < self.turn_prob)
        degrees = float(rng.uniform(*self.turn)) * float(rng.choice([-1.0, 1.0])) if turns else 0.0
        speed = float(rng.uniform(*self.speed))
        route = Route(length, degrees, self.radius, self.out if turns else 0.0)
        points = route.polyline(np.zeros(2), np.radians(heading))
        legs = f"{length:.2f},{degrees:+.0f},{self.radius:g},{route.straight_out:g}"
        return points, speed, f"route:{legs} at {heading:+.0f} deg, {speed:.2f} m/s"
