"""Commanded paths drawn for training: their shapes by hand, their ranges, their checks."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_synagent.motion.commands import CommandPaths


def test_a_line_straight_on_and_a_quarter_turn_by_hand():
    rng = np.random.default_rng(0)
    straight = CommandPaths(length=(1.0, 1.0), angle=0.0, turn_prob=0.0, speed=(0.5, 0.5))
    points, speed, name = straight.draw(rng)
    np.testing.assert_allclose(points[0], [0, 0], atol=1e-12)
    np.testing.assert_allclose(points[-1], [1, 0], atol=1e-12)
    assert speed == 0.5 and name.startswith("route:1.00,+0,1,0")
    # 1 m on, 90 degrees on a 1 m circle (the centre 1 m to that side of the corner), 1 m on
    turning = CommandPaths(
        length=(1.0, 1.0), angle=0.0, turn_prob=1.0, turn=(90.0, 90.0), radius=1.0, out=1.0
    )
    ends = set()
    for _ in range(20):
        points, _, _ = turning.draw(rng)
        end = points[-1]
        assert np.allclose(end, [2, 2], atol=1e-9) or np.allclose(end, [2, -2], atol=1e-9)
        ends.add(float(np.sign(end[1])))
    assert ends == {-1.0, 1.0}  # both ways


def test_draws_stay_within_their_ranges_and_cover_them():
    rng = np.random.default_rng(1)
    cp = CommandPaths(length=(0.5, 2.0), angle=30.0, turn_prob=0.0, speed=(0.4, 0.7))
    angles, lengths, speeds = [], [], []
    for _ in range(300):
        points, speed, _ = cp.draw(rng)
        angles.append(np.degrees(np.arctan2(points[-1, 1], points[-1, 0])))
        lengths.append(np.linalg.norm(points[-1]))
        speeds.append(speed)
    assert -30 - 1e-9 <= min(angles) < -25 and 25 < max(angles) <= 30 + 1e-9
    assert 0.5 - 1e-9 <= min(lengths) < 0.6 and 1.9 < max(lengths) <= 2.0 + 1e-9
    assert 0.4 <= min(speeds) < 0.45 and 0.65 < max(speeds) <= 0.7
    turning = CommandPaths(turn_prob=0.5)
    turns = [turning.draw(rng)[2].split(",")[1] != "+0" for _ in range(400)]
    assert abs(np.mean(turns) - 0.5) < 3 * np.sqrt(0.25 / 400)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"length": (2.0, 1.0)}, r"command_paths.length: \(2, 1\) is not \(low, high\)"),
        ({"speed": (0.7, 0.4)}, "command_paths.speed"),
        ({"angle": 200.0}, "at most 180"),
        ({"turn": (45.0, 270.0)}, "at most 180"),
        ({"length": (0.1, 1.0)}, "command_paths.length: .*at least 0.3 m"),
        ({"speed": (0.0, 0.5)}, "speed"),
    ],
)
def test_bad_ranges_are_named(kw, match):
    with pytest.raises(ValueError, match=match):
        CommandPaths(**kw)
