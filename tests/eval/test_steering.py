"""The steering evaluation's path set and its per-kind table, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_synagent.eval.control import ControlEpisode
from sb3_synagent.eval.steering import (
    HELDOUT_PATHS,
    format_kinds,
    kind_rows,
    path_kind,
    start_rows,
)
from sb3_synagent.motion.paths import check_path, parse_path


def test_the_heldout_set_is_the_issues():
    assert len(HELDOUT_PATHS) == 12
    for spec in HELDOUT_PATHS.values():
        check_path(spec)
    end = parse_path(HELDOUT_PATHS["line1.5_+20"].removeprefix("ahead:"))[-1]
    a = math.radians(20)
    np.testing.assert_allclose(end, [1.5 * math.cos(a), 1.5 * math.sin(a)], rtol=1e-5)
    np.testing.assert_allclose(parse_path("route:2,90,1,1")[-1], [3.0, 2.0], atol=1e-9)
    assert {path_kind(n) for n in HELDOUT_PATHS} == {"line1.0", "line1.5", "turn"}


def _ep(name, dist, fell=False, standing=True, clip="c", steps=10):
    term = "root_height" if fell else "clip_end"
    return ControlEpisode(clip, "box", name, steps, 10, dist, dist, term, fell, standing)


def test_kinds_by_hand():
    eps = [
        _ep("clip", 0.05),  # a clip's own path: a row of its own, not a commanded trial
        _ep("line1.0_+00", 0.1),
        _ep("line1.0_+20", 0.2, standing=False),  # arrived, then sank
        _ep("line1.0_-20", 0.5),
        _ep("turn_left", 0.25),
        _ep("turn_right", 1.2, fell=True, standing=False),
    ]
    own, line, turn, every = kind_rows(eps, 0.3)
    assert (own["kind"], own["trials"]) == ("clip", 1)
    assert (line["kind"], line["trials"], line["arrived"]) == ("line1.0", 3, 2)
    assert line["within"] == pytest.approx(2 / 3) and line["held"] == 0.5
    assert line["dist_2d"] == pytest.approx(0.8 / 3)
    assert (turn["within"], turn["fell"], turn["held"]) == (0.5, 0.5, 1.0)
    assert every["trials"] == 5 and every["within"] == pytest.approx(0.6)
    assert every["kind"] == "commanded"
    text = format_kinds({"student": [line, turn, every]})
    assert "| student | turn | 2 | 50 % | 0.72 | 50 % | 50 % | 100 % of 1 | 10-10 |" in text
    assert "| student | commanded | 5 | 60 % | 0.45 | 20 % | 60 % | 67 % of 3 | 10-10 |" in text


def test_starts_by_hand():
    """Per start: its commanded paths only, and the fewest and most steps they lasted."""
    eps = [
        _ep("new clip", 0.05, clip="a"),  # its own path: not a commanded trial
        _ep("line1.0_+00", 0.1, clip="a", steps=90),
        _ep("turn_left", 2.0, clip="a", steps=70),
        _ep("line1.0_+00", 0.9, clip="b", steps=8),
        _ep("turn_left", 3.0, clip="b", steps=9, fell=True, standing=False),
    ]
    a, b = start_rows(eps, 0.3)
    assert (a["kind"], a["trials"], a["arrived"], a["steps"]) == ("a", 2, 1, (70, 90))
    assert a["dist_2d"] == pytest.approx(1.05) and a["held"] == 1.0
    assert (b["kind"], b["trials"], b["within"], b["steps"]) == ("b", 2, 0.0, (8, 9))
    assert b["fell"] == 0.5 and math.isnan(b["held"])
    text = format_kinds({"student": [a, b]}, 0.3, "start")
    assert "| method | start | trials |" in text
    assert "| student | b | 2 | 0 % | 1.95 | 50 % | 50 % | - | 8-9 |" in text
