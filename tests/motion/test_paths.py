"""Commanded object paths: shapes and way-point files, walked at a speed, after a clip."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_synagent.motion.paths import (
    check_path,
    commanded_path,
    continued_path,
    parse_path,
    sample_path,
    turn_degrees,
    turned_path,
)


def test_shapes_by_hand():
    np.testing.assert_allclose(parse_path("line:3,-1"), [[0, 0], [3, -1]])
    left = parse_path("arc:2,90")
    np.testing.assert_allclose(left[0], [0, 0], atol=1e-12)
    np.testing.assert_allclose(left[-1], [2, 2], atol=1e-12)  # a quarter circle to the left
    np.testing.assert_allclose(np.linalg.norm(left - [0, 2], axis=1), 2.0, rtol=1e-12)
    np.testing.assert_allclose(parse_path("arc:2,-90")[-1], [2, -2], atol=1e-12)
    np.testing.assert_allclose(parse_path("arc:1,180")[-1], [0, 2], atol=1e-12)


@pytest.mark.parametrize(
    "spec, match",
    [
        ("line:3", "two numbers"),
        ("line:a,b", "floats"),
        ("arc:-1,90", "radius"),
        ("circle:2,1", "neither a shape"),
        ("missing.json", "neither a shape"),
    ],
)
def test_bad_specs_say_what_is_wrong(spec, match):
    with pytest.raises(ValueError, match=match):
        parse_path(spec)


def test_waypoint_files(tmp_path):
    (tmp_path / "p.json").write_text('{"waypoints": [[1, 0], [1, 2]]}')
    np.testing.assert_allclose(parse_path(tmp_path / "p.json"), [[0, 0], [1, 0], [1, 2]])
    (tmp_path / "p.csv").write_text("x,y\n0,0\n2,0\n")
    np.testing.assert_allclose(parse_path(tmp_path / "p.csv"), [[0, 0], [2, 0]])
    (tmp_path / "bad.json").write_text('{"points": [[1, 0]]}')
    with pytest.raises(ValueError, match="bad.json.*waypoints"):
        parse_path(tmp_path / "bad.json")
    (tmp_path / "bad.csv").write_text("1,nan\n")
    with pytest.raises(ValueError, match="bad.csv"):
        parse_path(tmp_path / "bad.csv")


def test_walked_at_its_speed_and_held():
    # 1 m at 0.5 m/s every 0.1 s: 20 moves of 5 cm, then 1 s held
    out = sample_path(np.array([[0, 0], [1, 0]]), np.array([2.0, 3.0, 0.8]), 0.1, 0.5, 1.0)
    assert out.shape == (21 + 10, 3)
    np.testing.assert_allclose(np.diff(out[:21, 0]), 0.05, rtol=1e-9)
    np.testing.assert_allclose(out[20:], [[3.0, 3.0, 0.8]] * 11)
    np.testing.assert_allclose(out[:, 1:], [[3.0, 0.8]] * len(out))


def test_from_rest_it_speeds_up_at_accel_then_walks_at_speed():
    # accel 1 m/s^2 to 1 m/s every 0.5 s: s = t^2 / 2 up to t = 1 s (0.5 m), then 0.5 + (t - 1):
    # 0, 0.125, 0.5, 1.0, 1.5 m; the 1.5 m line ends at t = 2 s (5 samples), then 0.5 s held
    out = sample_path(np.array([[0, 0], [1.5, 0]]), np.zeros(3), 0.5, 1.0, 0.5, accel=1.0)
    np.testing.assert_allclose(out[:, 0], [0, 0.125, 0.5, 1.0, 1.5, 1.5])
    # shorter than the ramp: s = t^2 / 2 reaches 0.3 m after sqrt(0.6) = 0.77 s, 2 steps of 0.5
    short = sample_path(np.array([[0, 0], [0.3, 0]]), np.zeros(3), 0.5, 1.0, 0.0, accel=1.0)
    np.testing.assert_allclose(short[:, 0], [0, 0.125, 0.3])
    # accel 0 is the constant walk
    np.testing.assert_allclose(
        sample_path(np.array([[0, 0], [1.5, 0]]), np.zeros(3), 0.5, 1.0, 0.0, accel=0.0)[:, 0],
        [0, 0.5, 1.0, 1.5],
    )
    with pytest.raises(ValueError, match=r"accel = -1.0: must be a number in \[0, 20\]"):
        sample_path(np.array([[0, 0], [1, 0]]), np.zeros(3), 0.5, accel=-1.0)
    clip = np.array([[1.0, 1.0, 0.5], [2.0, 1.0, 0.6]])
    ramped = commanded_path(clip, "from:line:0,1.5", dt=0.5, speed=1.0, hold=0.0, accel=1.0)
    np.testing.assert_allclose(ramped[:, 1], [1, 1.125, 1.5, 2.0, 2.5])


def test_continued_after_the_clip():
    clip = np.array([[0, 0, 0.1], [0.1, 0, 0.5], [0.2, 0, 0.9]])
    out = continued_path(clip, "line:0,1", dt=0.5, speed=1.0, hold=0.0)
    np.testing.assert_allclose(out[:3], clip)
    np.testing.assert_allclose(out[3:], [[0.2, 0.5, 0.9], [0.2, 1.0, 0.9]])


def test_a_turn_replaces_the_clip_path_by_it_turned_about_its_start():
    clip = np.array([[1.0, 1.0, 0.5], [2.0, 1.0, 0.6], [2.0, 2.0, 0.7]])
    left = turned_path(clip, 90.0)  # +x becomes +y, +y becomes -x
    np.testing.assert_allclose(
        left, [[1.0, 1.0, 0.5], [1.0, 2.0, 0.6], [0.0, 2.0, 0.7]], atol=1e-12
    )
    np.testing.assert_allclose(commanded_path(clip, "turn:90", 0.1), left)
    np.testing.assert_allclose(commanded_path(clip, "turn:0", 0.1), clip)
    assert turn_degrees("turn:-30") == -30.0 and turn_degrees("line:1,0") is None
    assert len(commanded_path(clip, "line:1,0", 0.1)) > len(clip)  # the others come after it
    check_path("turn:15")
    with pytest.raises(ValueError, match="'turn:' takes one number"):
        check_path("turn:left")
    with pytest.raises(ValueError, match="neither a shape"):
        check_path("spiral:1,2")


def test_from_walks_the_spec_from_the_clip_start_instead_of_after_it(tmp_path):
    clip = np.array([[1.0, 1.0, 0.5], [2.0, 1.0, 0.6], [2.0, 2.0, 0.7]])
    out = commanded_path(clip, "from:line:0,1", dt=0.5, speed=1.0, hold=0.5)
    # from (1, 1) at the start's height, 0.5 m a step, the end held one step
    np.testing.assert_allclose(out, [[1, 1, 0.5], [1, 1.5, 0.5], [1, 2, 0.5], [1, 2, 0.5]])
    route = tmp_path / "route.csv"
    route.write_text("x,y\n0,0\n1,0\n")
    np.testing.assert_allclose(
        commanded_path(clip, f"from:{route}", dt=1.0, speed=1.0, hold=0.0),
        [[1, 1, 0.5], [2, 1, 0.5]],
    )
    check_path("from:arc:1,45")
    with pytest.raises(ValueError, match="'from:' takes a shape"):
        check_path("from:")
    with pytest.raises(ValueError, match="neither a shape"):
        check_path("from:spiral:1,2")


@pytest.mark.parametrize(
    "spec, match",
    [
        ("line:inf,0", "must be finite"),
        ("line:nan,0", "must be finite"),
        ("arc:nan,45", "must be finite"),
        ("line:1e9,0", r"1e\+09 m long; at most 1000 m"),
        ("arc:1000,90", r"1571 m long; at most 1000 m"),
        ("turn:nan", "finite number of degrees"),
        ("turn:inf", "finite number of degrees"),
        ("from:line:0,inf", "must be finite"),
    ],
)
def test_non_finite_and_absurd_paths_are_refused_when_read(spec, match):
    with pytest.raises(ValueError, match=match):
        check_path(spec)


def test_a_walk_longer_than_the_step_limit_says_the_limit():
    from sb3_synagent.motion.paths import MAX_STEPS

    # 999 m at 0.01 m/s: 2,997,001 steps at 30 Hz
    with pytest.raises(ValueError, match=rf"takes 2997001 control steps; at most {MAX_STEPS}"):
        sample_path(np.array([[0.0, 0.0], [999.0, 0.0]]), np.zeros(3), 1 / 30, 0.01, 0.0)
    for bad in ({"speed": float("nan")}, {"hold": float("inf")}, {"accel": float("nan")}):
        with pytest.raises(ValueError, match=f"{next(iter(bad))} = "):
            sample_path(np.array([[0.0, 0.0], [1.0, 0.0]]), np.zeros(3), 1 / 30, **bad)


def test_ahead_paths_turn_with_the_carriers_heading():
    """``ahead:SPEC`` is ``from:SPEC`` in the frame of where the object first goes: the same
    command straight on for a pair facing any way."""
    from sb3_synagent.motion.paths import start_heading

    # a clip whose object rests, then moves along +y (heading 90 degrees)
    clip = np.array([[1.0, 2.0, 0.8]] * 3 + [[1.0, 2.0 + 0.05 * k, 0.8] for k in range(1, 9)])
    assert np.degrees(start_heading(clip)) == pytest.approx(90.0)
    ahead = commanded_path(clip, "ahead:line:1,0", dt=0.5, speed=1.0, hold=0.0)
    np.testing.assert_allclose(ahead[-1], [1.0, 3.0, 0.8], atol=1e-9)  # 1 m along +y
    left = commanded_path(clip, "ahead:line:0,1", dt=0.5, speed=1.0, hold=0.0)
    np.testing.assert_allclose(left[-1], [0.0, 2.0, 0.8], atol=1e-9)  # its left: -x
    world = commanded_path(clip, "from:line:1,0", dt=0.5, speed=1.0, hold=0.0)
    np.testing.assert_allclose(world[-1], [2.0, 2.0, 0.8], atol=1e-9)
    check_path("ahead:arc:1,-90")
    with pytest.raises(ValueError, match="'ahead:' takes a shape"):
        check_path("ahead:")
    with pytest.raises(ValueError, match="never moves 0.1 m"):
        commanded_path(clip[:3], "ahead:line:1,0", dt=0.5)


def test_a_route_shape_is_a_straight_a_turn_and_a_straight():
    pts = parse_path("route:2,90,1,0.5")  # 2 m on, a left turn of radius 1, 0.5 m on
    np.testing.assert_allclose(pts[-1], [3.0, 1.5], atol=1e-9)
    check_path("ahead:route:2,-90,1,0")
    with pytest.raises(ValueError, match="IN,TURN,RADIUS,OUT"):
        check_path("route:2,90,1,0,1")
    with pytest.raises(ValueError, match="--accel"):  # a route's ACCEL is a synthetic carry's
        check_path("route:2,90,1,0,1,0.27")
    with pytest.raises(ValueError, match=r"path 'route:2,90,0,1': .*radius > 0"):
        check_path("route:2,90,0,1")
