"""A policy's envelope and the measures of a commanded path, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_synagent.eval.envelope import Envelope, outside, path_measures, tightest_radius
from sb3_synagent.motion.paths import commanded_path, parse_path

ENVELOPE = Envelope(0.8, 0.7, 1.5, 3.0, 30.0, ("box_long",))  # a card's, by hand


def _clip():
    """An object at rest, then moving along +x (the pair's heading 0)."""
    return np.array([[0.0, 0.0, 0.8]] * 3 + [[0.05 * k, 0.0, 0.8] for k in range(1, 9)])


def test_a_circle_has_its_radius_and_a_line_none():
    a = np.linspace(0, np.pi / 2, 200)
    circle = np.stack([2 * np.cos(a), 2 * np.sin(a)], 1)
    assert tightest_radius(circle) == pytest.approx(2, rel=0.01)  # chords cut the curve a little
    assert tightest_radius(parse_path("line:1,0")) == float("inf")
    assert tightest_radius(parse_path("route:1,90,0.5,1")) == pytest.approx(0.5, rel=0.02)


def test_a_path_inside_and_one_outside_every_measure():
    clip = _clip()
    dt = 1 / 30
    inside = commanded_path(clip, "ahead:line:0.7,0.2", dt, speed=0.6, hold=0.5, accel=0.3)
    m = path_measures(inside, dt, clip)
    assert m["length"] == pytest.approx(np.hypot(0.7, 0.2), rel=1e-6)
    assert m["speed"] <= 0.6 + 1e-9
    assert m["heading_deg"] == pytest.approx(np.degrees(np.arctan2(0.2, 0.7)), abs=1e-6)
    assert outside(ENVELOPE, m, "box_long") == []
    far = commanded_path(clip, "ahead:route:1,-90,0.5,0.5", dt, speed=1.0, hold=1.0)
    why = outside(ENVELOPE, path_measures(far, dt, clip), "box_large")
    assert len(why) == 5 and why[0].startswith("2.29 m long (at most 0.8 m)")
    assert "(at most 0.7 m/s)" in why[1] and "radius (at least 1.5 m)" in why[2]
    assert "s with its hold (at most 3 s)" in why[3] and "trained on box_long" in why[4]
    side = commanded_path(clip, "ahead:line:0,0.5", dt, speed=0.5, hold=0.0)
    assert outside(ENVELOPE, path_measures(side, dt, clip), "box_long") == [
        "starts 90 degrees off the pair's heading (at most 30)"
    ]


def test_a_card_states_its_envelope_or_none():
    limits = {"max_length": 0.8, "max_speed": 0.7, "min_radius": 1.5, "max_seconds": 3.0}
    card = {"envelope": {**limits, "max_heading_deg": 30, "objects": ["box_long"]}}
    assert Envelope.from_card(card) == ENVELOPE
    assert Envelope.from_card({}) is None
    with pytest.raises(ValueError, match=r"c.json: field 'envelope': unknown \['max_len'\]"):
        Envelope.from_card({"envelope": {"max_len": 1}}, "c.json")
