"""Commanded object paths: where the object must go, as a shape or a file of way-points.

A path is given in the world's ground plane relative to the object's start, in metres:

- ``line:DX,DY``: a straight line by ``(DX, DY)``;
- ``arc:R,DEG``: an arc of radius ``R`` starting along +x, turning ``DEG`` degrees (positive:
  to the left, counter-clockwise seen from above);
- ``route:IN,TURN,R,OUT``: ``IN`` metres along +x, a ``TURN``-degree turn on a circle of
  radius ``R``, ``OUT`` metres on (:class:`Route`, the synthetic carries' routes);
- a ``.json`` file (``{"waypoints": [[x, y], ...]}`` or a bare list) or a ``.csv`` file
  (columns ``x,y``, a header line allowed) of way-points, the first at or near ``(0, 0)``;
- ``turn:DEG``: not after the clip but instead of it: the clip's own object path turned about
  its start by ``DEG`` degrees on the ground plane (positive: to the left), its timing and
  heights kept. A route the policy never saw with the motion it knows: does it read its
  condition, or replay the clip?
- ``from:SPEC``: not after the clip but instead of it: the shape or way-point file ``SPEC``
  walked from the object's start (its first position, at that height), e.g.
  ``from:arc:1,45`` or ``from:route.csv``: a route of the user's own from where the clip
  begins.
- ``ahead:SPEC``: as ``from:SPEC``, its x axis along the carriers' heading at the start
  (:func:`start_heading`: where the clip's own object path first goes) instead of the
  world's: ``ahead:line:1,0`` is 1 m straight on, ``ahead:arc:1,-90`` a right turn, whatever
  way the pair faces.

:func:`sample_path` walks the polyline at ``speed`` at the control rate, at the start's
height, and holds the last point for ``hold`` seconds; with ``accel`` the walk starts from rest
and speeds up at ``accel`` m/s^2 until it reaches ``speed`` (what a carried object can follow:
a synthetic route with ``ACCEL`` starts so), without it at ``speed`` from the first step.
:func:`continued_path` puts it after a clip's own object path (Stage III's new trajectories:
lift and carry as the clip does, then go where the command says); :func:`commanded_path`
either that or a turned route.
"""

from __future__ import annotations

import csv
import json
from dataclasses import astuple, dataclass
from pathlib import Path

import numpy as np

SHAPES = ("line", "arc", "route")
TURN = "turn"
FROM = "from"
AHEAD = "ahead"
#: How far (m, ground plane) the clip's own object path must go to give the start heading.
HEADING_RUN = 0.1

#: The longest path (m) a spec may describe: far beyond any carry (the anchors': 10 m).
MAX_LENGTH = 1000.0
#: The most control steps a walked path may take (about 55 min at 30 Hz).
MAX_STEPS = 100_000
#: The pace options' allowed ranges: (low, high, whether low itself is allowed, unit).
PACE = {
    "speed": (0.0, 10.0, False, "m/s"),
    "accel": (0.0, 20.0, True, "m/s^2"),
    "hold": (0.0, 600.0, True, "s"),
}


def _heading(a: float) -> np.ndarray:
    return np.array([np.cos(a), np.sin(a)])


@dataclass(frozen=True)
class Route:
    """A carry's route, from where the carriers stand with the object lifted: ``straight_in``
    metres ahead, a turn of ``turn_deg`` degrees (+ to the left) on a circle of ``radius``
    metres, ``straight_out`` metres; there they stop and hold the object for ``hold``
    seconds before putting it down. ``accel`` (m/s^2): the synthetic carry's pace, from rest
    speeding up at that rate to its walking speed, on at that speed, slowing down at the same
    rate to the stop (the pace of :func:`sample_path`'s commanded paths, which start so); 0:
    one minimum-jerk sweep of the whole route. Written ``IN,TURN,RADIUS,OUT[,HOLD[,ACCEL]]``
    (:meth:`parse`), e.g. ``1.5,90,1.0,1.0,1.0`` or ``1,45,1,1,1,0.27``."""

    straight_in: float
    turn_deg: float
    radius: float
    straight_out: float
    hold: float = 0.0
    accel: float = 0.0

    def __post_init__(self):
        if not np.isfinite(astuple(self)).all():
            raise ValueError(f"route {self.spec()}: every number must be finite")
        if min(self.straight_in, self.straight_out, self.hold) < 0 or self.radius <= 0:
            raise ValueError(
                f"route {self.spec()}: straight stretches and hold >= 0, radius > 0 (m)"
            )
        if not 0 <= self.accel <= PACE["accel"][1]:
            raise ValueError(
                f"route {self.spec()}: ACCEL in [0, {PACE['accel'][1]:g}] m/s^2 "
                "(0: a minimum-jerk sweep)"
            )
        if abs(self.turn_deg) > 180:
            raise ValueError(f"route {self.spec()}: a turn of at most 180 degrees either way")
        if self.length < 0.3:
            raise ValueError(f"route {self.spec()}: {self.length:.2f} m; a carry of at least 0.3 m")

    @classmethod
    def parse(cls, spec: str) -> Route:
        try:
            values = [float(v) for v in str(spec).split(",")]
        except ValueError:
            raise ValueError(
                f"route {spec!r}: not IN,TURN,RADIUS,OUT[,HOLD[,ACCEL]] numbers"
            ) from None
        if len(values) not in (4, 5, 6):
            raise ValueError(
                f"route {spec!r}: IN,TURN,RADIUS,OUT[,HOLD[,ACCEL]], got {len(values)} numbers"
            )
        return cls(*values)

    def spec(self) -> str:
        values = astuple(self)
        return ",".join(f"{v:g}" for v in (values if self.accel else values[:-1]))

    @property
    def length(self) -> float:
        """Metres walked: both stretches and the arc."""
        return self.straight_in + abs(np.radians(self.turn_deg)) * self.radius + self.straight_out

    def suffix(self) -> str:
        """The clip-name suffix: ``_s150t+090r100s100`` (cm, degrees), ``h10`` (tenths of a
        second) where it holds, ``a027`` (cm/s^2) where it is paced by ``accel``."""
        cm = lambda v: f"{round(v * 100):03d}"  # noqa: E731
        hold = f"h{round(self.hold * 10):02d}" if self.hold else ""
        pace = f"a{cm(self.accel)}" if self.accel else ""
        turn = f"t{self.turn_deg:+04.0f}"
        legs = f"_s{cm(self.straight_in)}{turn}r{cm(self.radius)}s{cm(self.straight_out)}"
        return legs + hold + pace

    def polyline(self, p0: np.ndarray, h0: float, step: float = 0.01) -> np.ndarray:
        """``(K, 2)`` points every ``step`` metres or closer, from ``p0`` heading ``h0``."""
        pts = [np.asarray(p0, float)[None]]
        n = max(2, int(np.ceil(self.straight_in / step)) + 1)
        pts.append(p0 + np.linspace(0, self.straight_in, n)[1:, None] * _heading(h0))
        corner = pts[-1][-1]
        turn = np.radians(self.turn_deg)
        if turn:
            side = np.sign(turn)
            centre = corner + side * self.radius * _heading(h0 + np.pi / 2)
            m = max(2, int(np.ceil(abs(turn) * self.radius / step)) + 1)
            a = h0 - side * np.pi / 2 + np.linspace(0, turn, m)[1:]
            pts.append(centre + self.radius * np.stack([np.cos(a), np.sin(a)], 1))
        end, h1 = pts[-1][-1], h0 + turn
        n = max(2, int(np.ceil(self.straight_out / step)) + 1)
        pts.append(end + np.linspace(0, self.straight_out, n)[1:, None] * _heading(h1))
        out = np.concatenate(pts)
        keep = np.r_[True, np.linalg.norm(np.diff(out, axis=0), axis=1) > 1e-9]
        return out[keep]


def pace_error(name: str, value: float) -> str | None:
    """Why ``value`` is not allowed for pace option ``name`` (None: it is)."""
    low, high, closed, unit = PACE[name]
    ok = np.isfinite(value) and (value >= low if closed else value > low) and value <= high
    if ok:
        return None
    bracket = "[" if closed else "("
    return f"{name} = {value}: must be a number in {bracket}{low:g}, {high:g}] {unit}"


def check_pace(speed: float, hold: float, accel: float) -> None:
    """Every pace value within :data:`PACE`, or a ``ValueError`` naming it and its range."""
    for name, value in (("speed", speed), ("hold", hold), ("accel", accel)):
        why = pace_error(name, float(value))
        if why:
            raise ValueError(why)


def _argument(spec: str | Path, kind: str) -> str | None:
    """What follows ``kind:`` in ``spec`` (None where ``spec`` is not of that kind)."""
    head, sep, arg = str(spec).partition(":")
    return arg if sep and head == kind else None


def turn_degrees(spec: str | Path) -> float | None:
    """The degrees of a ``turn:DEG`` spec (None for any other spec); an error names a bad
    number."""
    arg = _argument(spec, TURN)
    if arg is None:
        return None
    try:
        degrees = float(arg)
    except ValueError:
        raise ValueError(f"path {str(spec)!r}: 'turn:' takes one number of degrees") from None
    if not np.isfinite(degrees):
        raise ValueError(f"path {str(spec)!r}: 'turn:' takes a finite number of degrees")
    return degrees


def check_path(spec: str | Path) -> None:
    """Read ``spec`` as :func:`commanded_path` will (a shape, a way-point file or a turn), so
    a bad one is named before any work."""
    if turn_degrees(spec) is None:
        parse_path(from_start(spec) or from_start(spec, AHEAD) or spec)


def from_start(spec: str | Path, kind: str = FROM) -> str | None:
    """The inner spec of a ``from:SPEC`` (or ``kind:SPEC``) spec (None for any other)."""
    inner = _argument(spec, kind)
    if inner is None:
        return None
    if not inner:
        raise ValueError(f"path {str(spec)!r}: '{kind}:' takes a shape or a way-point file")
    return inner


def start_heading(clip_path: np.ndarray, run: float = HEADING_RUN) -> float:
    """The carriers' heading at the start (radians, world ground plane): the direction from
    the object's first position to the first one ``run`` metres or more away from it, along
    the clip's own object path ``(T, 3)``; an error where the object never moves that far."""
    p = np.asarray(clip_path, np.float64)[:, :2]
    far = np.flatnonzero(np.linalg.norm(p - p[0], axis=1) >= run)
    if not len(far):
        raise ValueError(
            f"the clip's object never moves {run:g} m: it has no heading for an 'ahead:' path "
            "(give a world-frame one, from:SPEC)"
        )
    d = p[far[0]] - p[0]
    return float(np.arctan2(d[1], d[0]))


def turned_path(clip_path: np.ndarray, degrees: float) -> np.ndarray:
    """``(T, 3)``: ``clip_path`` turned about its first point by ``degrees`` on the ground
    plane (positive: counter-clockwise seen from above), heights kept."""
    p = np.array(clip_path, np.float64)
    a = np.radians(degrees)
    turn = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    p[:, :2] = p[0, :2] + (p[:, :2] - p[0, :2]) @ turn.T
    return p


def parse_path(spec: str | Path) -> np.ndarray:
    """``(K, 2)`` way-points (relative, metres) of a shape spec or a way-point file; errors
    name the spec (or the file) and what is wrong."""
    text = str(spec)
    kind, sep, args = text.partition(":")
    if sep and kind == "route":
        if len(args.split(",")) != 4:
            raise ValueError(
                f"path {text!r}: 'route' takes IN,TURN,RADIUS,OUT (the end's hold is --hold, "
                "its pace --speed and --accel)"
            )
        try:
            return _within_length(Route.parse(args).polyline(np.zeros(2), 0.0), text)
        except ValueError as exc:
            raise ValueError(f"path {text!r}: {exc}") from None
    if sep and kind in SHAPES:
        try:
            values = [float(v) for v in args.split(",")]
        except ValueError:
            raise ValueError(f"path {text!r}: the numbers after '{kind}:' must be floats") from None
        if len(values) != 2:
            raise ValueError(f"path {text!r}: '{kind}' takes two numbers, got {len(values)}")
        if not np.isfinite(values).all():
            raise ValueError(f"path {text!r}: the numbers after '{kind}:' must be finite")
        if kind == "line":
            return _within_length(np.array([[0.0, 0.0], values]), text)
        radius, degrees = values
        if radius <= 0:
            raise ValueError(f"path {text!r}: the arc's radius must be > 0")
        if radius * abs(np.radians(degrees)) > MAX_LENGTH:
            raise ValueError(
                f"path {text!r}: {radius * abs(np.radians(degrees)):.4g} m long; at most "
                f"{MAX_LENGTH:g} m"
            )
        turn = np.radians(degrees)
        n = max(2, int(np.ceil(abs(turn) * radius / 0.05)) + 1)  # a point every 5 cm
        a = np.linspace(0.0, turn, n)
        side = np.sign(turn) or 1.0
        return np.stack([radius * np.sin(np.abs(a)), side * radius * (1 - np.cos(a))], 1)
    path = Path(text)
    if not path.exists():
        raise ValueError(
            f"path {text!r}: neither a shape ({', '.join(s + ':A,B' for s in SHAPES)}) nor an "
            "existing .json/.csv file of way-points"
        )
    return _within_length(_read_waypoints(path), text)


def _within_length(points: np.ndarray, text: str) -> np.ndarray:
    length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    if length > MAX_LENGTH:
        raise ValueError(f"path {text!r}: {length:.4g} m long; at most {MAX_LENGTH:g} m")
    return points


def _read_waypoints(path: Path) -> np.ndarray:
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(path.read_text())
            points = data.get("waypoints") if isinstance(data, dict) else data
            if points is None:
                raise ValueError("field 'waypoints' missing")
        elif path.suffix.lower() == ".csv":
            rows = [r for r in csv.reader(path.read_text().splitlines()) if r]
            if rows and not _numeric(rows[0]):
                rows = rows[1:]  # a header
            points = [[float(v) for v in r[:2]] for r in rows]
        else:
            raise ValueError("not a .json or .csv file")
        out = np.asarray(points, np.float64)
    except (ValueError, TypeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a way-point file ({exc})") from None
    if out.ndim != 2 or out.shape[1] != 2 or len(out) < 1 or not np.isfinite(out).all():
        raise ValueError(f"{path}: way-points must be finite [x, y] pairs, got shape {out.shape}")
    if np.linalg.norm(out[0]) > 1e-6:
        out = np.concatenate([np.zeros((1, 2)), out])  # from the start
    return out


def _numeric(row: list[str]) -> bool:
    try:
        [float(v) for v in row[:2]]
    except ValueError:
        return False
    return True


def sample_path(
    waypoints: np.ndarray,
    start: np.ndarray,
    dt: float,
    speed: float = 0.5,
    hold: float = 1.0,
    accel: float = 0.0,
) -> np.ndarray:
    """``(T, 3)`` per-step targets: ``start`` ``(3,)`` plus the way-points walked at ``speed``
    m/s every ``dt`` s at ``start``'s height, the last point held ``hold`` s; ``accel`` > 0
    m/s^2: from rest, speeding up at that rate to ``speed`` (0: at ``speed`` from the start)."""
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"need a finite dt > 0, got {dt}")
    check_pace(speed, hold, accel)
    waypoints = np.asarray(waypoints, np.float64)
    seg = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(arc[-1])
    ramp = speed / accel if accel > 0 else 0.0  # seconds to reach ``speed``
    ramp_dist = 0.5 * speed * ramp
    if total <= 0:
        moving = 1
    elif accel == 0:
        moving = int(np.ceil(total / (speed * dt))) + 1
    elif total <= ramp_dist:
        moving = int(np.ceil(np.sqrt(2 * total / accel) / dt)) + 1
    else:
        moving = int(np.ceil((ramp + (total - ramp_dist) / speed) / dt)) + 1
    steps = moving + int(round(hold / dt))
    if steps > MAX_STEPS:
        raise ValueError(
            f"a path of {total:.4g} m at {speed:g} m/s, held {hold:g} s, takes {steps} control "
            f"steps; at most {MAX_STEPS} (shorten it, or walk it faster)"
        )
    t = np.arange(steps) * dt
    walked = np.where(t < ramp, 0.5 * accel * t**2, ramp_dist + speed * (t - ramp))
    s = np.minimum(walked, total)
    xy = np.stack([np.interp(s, arc, waypoints[:, k]) for k in (0, 1)], 1)
    return np.column_stack([start[0] + xy[:, 0], start[1] + xy[:, 1], np.full(len(s), start[2])])


def continued_path(
    clip_path: np.ndarray,
    spec: str | Path,
    dt: float,
    speed: float = 0.5,
    hold: float = 1.0,
    accel: float = 0.0,
) -> np.ndarray:
    """``(T, 3)``: a clip's own object path ``(T_c, 3)``, then the commanded path ``spec``
    from its last point."""
    clip_path = np.asarray(clip_path, np.float64)
    tail = sample_path(parse_path(spec), clip_path[-1], dt, speed, hold, accel)
    return np.concatenate([clip_path, tail[1:]])


def commanded_path(
    clip_path: np.ndarray,
    spec: str | Path,
    dt: float,
    speed: float = 0.5,
    hold: float = 1.0,
    accel: float = 0.0,
) -> np.ndarray:
    """``(T, 3)`` targets of a commanded path ``spec`` for a clip whose own object path is
    ``clip_path``: a ``turn:DEG`` spec turns that path (:func:`turned_path`), a ``from:SPEC``
    one walks ``SPEC`` from its first point instead, ``ahead:SPEC`` the same turned to the
    start heading (:func:`start_heading`), any other is walked after it
    (:func:`continued_path`)."""
    degrees = turn_degrees(spec)
    if degrees is not None:
        return turned_path(clip_path, degrees)
    start = np.asarray(clip_path, np.float64)[0]
    inner = from_start(spec)
    if inner is not None:
        return sample_path(parse_path(inner), start, dt, speed, hold, accel)
    ahead = from_start(spec, AHEAD)
    if ahead is not None:
        return ahead_path(clip_path, parse_path(ahead), dt, speed, hold, accel)
    return continued_path(clip_path, spec, dt, speed, hold, accel)


def ahead_path(
    clip_path: np.ndarray,
    waypoints: np.ndarray,
    dt: float,
    speed: float = 0.5,
    hold: float = 1.0,
    accel: float = 0.0,
) -> np.ndarray:
    """``(T, 3)``: ``waypoints`` ``(K, 2)`` (x along the carriers' heading at the start of
    ``clip_path``, :func:`start_heading`) walked from the clip's first object position."""
    start = np.asarray(clip_path, np.float64)[0]
    a = start_heading(clip_path)
    turn = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return sample_path(np.asarray(waypoints) @ turn.T, start, dt, speed, hold, accel)
