"""Scripts of the synthetic clips: one person, or two, carrying a catalogue object.

Each script strings phases together: walk up to the object, reach, lift, carry along a curved
path, put down, let go, stand. The object rests on the floor whenever it is not held, and while
held it moves rigidly with the hands' grasp points.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from sb3_synagent.body.humanoid import standing_height
from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.motion.paths import Route
from sb3_synagent.motion.synthetic.ik import min_jerk, yaw_matrix
from sb3_synagent.motion.synthetic.person import (
    ARM_MARGIN,
    Grasp,
    PersonTrack,
    end_grasps,
    realize,
    side_grasps,
)
from sb3_synagent.motion.synthetic.posing import upper_body
from sb3_synagent.objects.asset import ObjectAsset

WALK_SPEED = 0.9
CARRY_SPEED = 0.75
STANCE_GAP = 0.3  # root to the object's near face when picking up: room for the knees
CARRY_GAP = 0.22  # root to the carried object's near face: room for the thighs
SIDE_GRASP_ELBOWS = (1.2, 0.7)  # (outwards, backwards): forearms clear of the object's sides
END_GRASP_ELBOWS = (0.6, 1.0)


class ScriptError(ValueError):
    """A script cannot be played with this object and body (e.g. out of reach)."""


def closest_on(mesh: trimesh.Trimesh):
    """Query function: points ``(Q, 3)`` -> closest surface points and outward normals."""

    def query(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts, _, tri = trimesh.proximity.closest_point(mesh, q)
        normal = mesh.face_normals[tri]
        flip = np.sum((q - pts) * normal, axis=1) < 0
        normal[flip] *= -1
        return pts, normal

    return query


def hermite(p0, d0, p1, d1, n: int = 400) -> np.ndarray:
    """``(n, 2)`` points of the cubic Hermite curve from ``p0`` (tangent ``d0``) to ``p1``."""
    s = np.linspace(0, 1, n)[:, None]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * p0 + h10 * d0 + h01 * p1 + h11 * d1


def trapezoid(length: float, speed: float, accel: float, fps: float) -> np.ndarray:
    """Distance walked at each frame ``(T,)``: from rest at ``accel`` m/s^2 up to ``speed``, on
    at ``speed``, down at ``accel`` to a stop at ``length`` (a peak below ``speed`` where the
    route is too short to reach it); the last frame at ``length``."""
    if length <= 0:
        return np.zeros(1)
    peak = min(speed, float(np.sqrt(accel * length)))
    ramp = peak / accel
    cruise = (length - peak * ramp) / peak
    total = 2 * ramp + cruise
    t = np.r_[np.arange(int(np.ceil(total * fps))) / fps, total]
    up = 0.5 * accel * np.minimum(t, ramp) ** 2
    on = peak * np.clip(t - ramp, 0.0, cruise)
    down = np.maximum(t - ramp - cruise, 0.0)
    return np.minimum(up + on + peak * down - 0.5 * accel * down**2, length)


def walk(
    path: np.ndarray, speed: float, fps: float, accel: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``(T, 2)`` and tangent headings ``(T,)`` along a dense path, starting and
    stopping at rest: minimum-jerk in time, or with ``accel`` > 0 :func:`trapezoid`'s pace."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    arc = np.r_[0.0, np.cumsum(seg)]
    if accel > 0:
        s = trapezoid(float(arc[-1]), speed, accel, fps)
    else:
        duration = arc[-1] / speed * 1.6 + 0.4
        n = max(2, int(round(duration * fps)))
        s = min_jerk(np.linspace(0, 1, n)) * arc[-1]
    xy = np.stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])], axis=1)
    tangent = np.gradient(path, axis=0)
    ang = np.unwrap(np.arctan2(tangent[:, 1], tangent[:, 0]))
    return xy, np.interp(s, arc, ang)


def _dir(a: float) -> np.ndarray:
    return np.array([np.cos(a), np.sin(a)])


@dataclass
class Timeline:
    """Per-frame tracks of every person and of the object, grown phase by phase."""

    n_people: int
    xy: list[list[np.ndarray]] = field(default_factory=list)
    heading: list[list[np.ndarray]] = field(default_factory=list)
    hold: list[np.ndarray] = field(default_factory=list)
    obj_pos: list[np.ndarray] = field(default_factory=list)
    obj_yaw: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self):
        self.xy = [[] for _ in range(self.n_people)]
        self.heading = [[] for _ in range(self.n_people)]

    def add(self, xy, heading, hold, obj_pos, obj_yaw) -> None:
        n = len(hold)
        for i in range(self.n_people):
            self.xy[i].append(np.broadcast_to(xy[i], (n, 2)).copy())
            self.heading[i].append(np.broadcast_to(heading[i], (n,)).copy())
        self.hold.append(np.asarray(hold, float))
        self.obj_pos.append(np.broadcast_to(obj_pos, (n, 3)).copy())
        self.obj_yaw.append(np.broadcast_to(obj_yaw, (n,)).copy())

    def last(self):
        return (
            [x[-1][-1] for x in self.xy],
            [h[-1][-1] for h in self.heading],
            self.obj_pos[-1][-1],
            self.obj_yaw[-1][-1],
        )

    def arrays(self):
        cat = np.concatenate
        return (
            [cat(x) for x in self.xy],
            [np.unwrap(cat(h)) for h in self.heading],
            cat(self.hold),
            cat(self.obj_pos),
            np.unwrap(cat(self.obj_yaw)),
        )


def _frames(seconds: float, fps: float) -> int:
    return max(2, int(round(seconds * fps)))


def carry_height(skel: Skeleton, grasps_person: list[np.ndarray]) -> float:
    """Height offset that puts the grasp points (person frame, object centre at z = 0)
    comfortably within reach of a walking person's shoulders."""
    z_walk = standing_height(skel) - 0.07
    zero = np.zeros(1)
    _, p = upper_body(skel, np.array([[0.0, 0.0, z_walk]]), zero, zero, zero)
    arm = np.linalg.norm(skel.offsets[skel.index("L_Elbow")]) + np.linalg.norm(
        skel.offsets[skel.index("L_Wrist")]
    )
    reach = 0.9 * ARM_MARGIN * arm
    wanted = []
    for k, s in enumerate("LR"):
        sh = p[f"{s}_Shoulder"][0]
        rho = np.linalg.norm(grasps_person[k][:2] - sh[:2])
        if rho >= reach:
            raise ScriptError(f"grasp {rho:.2f} m from the shoulder, beyond reach {reach:.2f} m")
        wanted.append(sh[2] - 0.75 * np.sqrt(reach**2 - rho**2) - grasps_person[k][2])
    return float(np.mean(wanted))


def _grasp_in_person(g: Grasp, offset: np.ndarray, yaw_rel: float) -> np.ndarray:
    return offset + yaw_matrix(np.array(yaw_rel)) @ g.point


def solo_script(
    skel: Skeleton,
    asset: ObjectAsset,
    rng: np.random.Generator,
    fps: float,
    turn: float | None = None,
    speed: float | None = None,
    backward: bool = False,
):
    """One person walks to ``asset``, lifts it by its sides, carries it and puts it down
    (``turn``, ``speed``, ``backward``: see :func:`_hold_lift_carry`)."""
    ext = np.ptp(asset.bounds, axis=0)
    closest = closest_on(asset.visual)
    # face the object across its shallower side, provided the other side fits between the hands
    fits = [a for a in (0, 1) if ext[1 - a] <= 0.62]
    if not fits:
        raise ScriptError(f"'{asset.name}' is {ext[:2].min():.2f} m wide: too wide for one person")
    axis = min(fits, key=lambda a: ext[a])
    fwd_angle = (0.0 if axis == 0 else np.pi / 2) + (np.pi if rng.random() < 0.5 else 0.0)
    fwd_local = np.array([np.cos(fwd_angle), np.sin(fwd_angle), 0.0])
    lat_local = np.array([-fwd_local[1], fwd_local[0], 0.0])
    grasps = side_grasps(asset.surface_points, closest, lat_local, fwd_local)
    depth = float(ext[axis])
    psi_o = rng.uniform(-np.pi, np.pi)
    c0 = np.r_[rng.uniform(-0.5, 0.5, 2), asset.rest_height]
    psi_p = psi_o + fwd_angle
    stance = c0[:2] - _dir(psi_p) * (depth / 2 + STANCE_GAP)
    offset = np.array([depth / 2 + CARRY_GAP, 0.0, 0.0])
    yaw_rel = -fwd_angle
    offset[2] = carry_height(skel, [_grasp_in_person(g, offset, yaw_rel) for g in grasps])

    tl = Timeline(1)
    start_dir = psi_p + rng.uniform(-2.2, 2.2) + np.pi
    start = stance + _dir(start_dir) * rng.uniform(1.8, 3.0)
    head0 = np.arctan2(*(stance - start)[::-1]) + rng.uniform(-0.6, 0.6)
    dist = np.linalg.norm(stance - start)
    xy, hd = walk(hermite(start, _dir(head0) * dist, stance, _dir(psi_p) * dist), WALK_SPEED, fps)
    tl.add([xy], [hd], np.zeros(len(xy)), c0, psi_o)
    args = (tl, fps, rng, [stance], [psi_p], c0, psi_o, offset, yaw_rel)
    _hold_lift_carry(*args, solo=True, turn=turn, speed=speed, backward=backward)
    return tl, [grasps]


def _hold_lift_carry(
    tl: Timeline,
    fps,
    rng,
    stances,
    headings,
    c0,
    psi_o,
    offset,
    yaw_rel,
    solo: bool,
    pair_offsets=None,
    turn: float | None = None,
    speed: float | None = None,
    backward: bool = False,
    route: Route | None = None,
) -> None:
    """Reach, lift, carry along a curve, put down, release, stand: shared by both scripts.

    ``turn``: the carry's change of heading (radians, + to the left); None draws it. The draw
    is made either way, so clips of one seed differ only in their carry (branches from one
    start: :func:`~sb3_synagent.motion.synthetic.synthesize`'s ``branches``). ``speed``: the
    carry's walking speed (m/s; None: :data:`CARRY_SPEED`). ``backward`` (solo only): the
    person carries walking backwards, the object still in front of them, as the front carrier
    of a two-person carry does. ``route``: the carry along that :class:`Route` (its stop
    held) instead of the drawn curve (pairs only; the draws are made either way)."""
    n = _frames(0.4, fps)
    tl.add(stances, headings, np.zeros(n), c0, psi_o)
    n = _frames(1.5, fps)
    tl.add(stances, headings, min_jerk(np.linspace(0, 1, n)), c0, psi_o)
    n = _frames(1.6, fps)
    s = min_jerk(np.linspace(0, 1, n))[:, None]
    if solo:
        carry0 = np.r_[stances[0], 0.0] + yaw_matrix(np.array(headings[0])) @ offset
    else:
        carry0 = np.r_[c0[:2], offset[2]]
    tl.add(stances, headings, np.ones(n), (1 - s) * c0 + s * carry0, psi_o)
    # carry along a curved path
    drawn = rng.choice([-1.0, 1.0]) * rng.uniform(0.4, 1.3)
    turn = drawn if turn is None else float(turn)
    length = rng.uniform(2.2, 3.5)
    if solo:
        p0, h0 = stances[0], headings[0] + (np.pi if backward else 0.0)
    else:
        p0, h0 = c0[:2], psi_o + (np.pi if rng.random() < 0.5 else 0.0)
    if route is None:
        p1 = p0 + _dir(h0 + turn / 2) * length
        curve = hermite(p0, _dir(h0) * length, p1, _dir(h0 + turn) * length)
    else:
        curve = route.polyline(p0, h0)
    xy, hd = walk(curve, speed or CARRY_SPEED, fps, route.accel if route else 0.0)
    if solo:
        face = hd - np.pi if backward else hd  # the heading starts where the lift left it
        obj = np.concatenate([xy, np.zeros((len(xy), 1))], 1) + np.einsum(
            "tij,j->ti", yaw_matrix(face), offset
        )
        tl.add([xy], [face], np.ones(len(xy)), obj, face - (headings[0] - psi_o))
    else:
        yaw = psi_o + (hd - hd[0])
        people = [xy + np.einsum("tij,j->ti", yaw_matrix(yaw)[:, :2, :2], o) for o in pair_offsets]
        heads = [h + (hd - hd[0]) for h in headings]
        obj = np.concatenate([xy, np.full((len(xy), 1), offset[2])], 1)
        tl.add(people, heads, np.ones(len(xy)), obj, yaw)
    people, heads, obj_end, yaw_end = tl.last()
    if route is not None and route.hold > 0:  # stopped, the object held still
        tl.add(people, heads, np.ones(_frames(route.hold, fps)), obj_end, yaw_end)
    ground = np.r_[obj_end[:2], c0[2]]
    n = _frames(1.6, fps)
    s = min_jerk(np.linspace(0, 1, n))[:, None]
    tl.add(people, heads, np.ones(n), (1 - s) * obj_end + s * ground, yaw_end)
    n = _frames(1.2, fps)
    tl.add(people, heads, 1 - min_jerk(np.linspace(0, 1, n)), ground, yaw_end)
    tl.add(people, heads, np.zeros(_frames(1.5, fps)), ground, yaw_end)


def pair_script(
    skels: tuple[Skeleton, Skeleton],
    asset: ObjectAsset,
    rng: np.random.Generator,
    fps: float,
    turn: float | None = None,
    speed: float | None = None,
    route: Route | None = None,
):
    """Two people walk to the ends of a long object, lift it together, carry it, put it down
    (``turn``, ``speed``, ``route``: see :func:`_hold_lift_carry`)."""
    ext = np.ptp(asset.bounds, axis=0)
    closest = closest_on(asset.visual)
    axis = 0 if ext[0] >= ext[1] else 1
    long_angle = 0.0 if axis == 0 else np.pi / 2
    half = float(ext[axis]) / 2 + 0.3
    psi_o = rng.uniform(-np.pi, np.pi)
    c0 = np.r_[rng.uniform(-0.5, 0.5, 2), asset.rest_height]
    tl = Timeline(2)
    stances, headings, grasps, offsets_local = [], [], [], []
    walks = []
    for side in (1.0, -1.0):
        fwd_angle = long_angle + (np.pi if side > 0 else 0.0)  # face the object centre
        fwd_local = np.array([np.cos(fwd_angle), np.sin(fwd_angle), 0.0])
        lat_local = np.array([-fwd_local[1], fwd_local[0], 0.0])
        grasps.append(end_grasps(asset.surface_points, closest, lat_local, fwd_local, 0.22))
        off = -fwd_local[:2] * half
        offsets_local.append(off)
        psi_p = psi_o + fwd_angle
        stance = c0[:2] + yaw_matrix(np.array(psi_o))[:2, :2] @ off
        stances.append(stance)
        headings.append(psi_p)
        start = stance + _dir(psi_p + np.pi + rng.uniform(-1.5, 1.5)) * rng.uniform(1.5, 2.8)
        head0 = np.arctan2(*(stance - start)[::-1]) + rng.uniform(-0.5, 0.5)
        dist = np.linalg.norm(stance - start)
        walks.append(
            walk(hermite(start, _dir(head0) * dist, stance, _dir(psi_p) * dist), WALK_SPEED, fps)
        )
    heights = []
    for i in range(2):
        yaw_rel = -(headings[i] - psi_o)
        person_frame_obj = np.r_[half, 0.0, 0.0]
        heights.append(
            carry_height(
                skels[i], [_grasp_in_person(g, person_frame_obj, yaw_rel) for g in grasps[i]]
            )
        )
    lift = float(np.mean(heights))
    n = max(len(w[0]) for w in walks)
    xy = [np.concatenate([w[0], np.repeat(w[0][-1:], n - len(w[0]), 0)]) for w in walks]
    hd = [np.concatenate([w[1], np.repeat(w[1][-1:], n - len(w[1]), 0)]) for w in walks]
    tl.add(xy, hd, np.zeros(n), c0, psi_o)
    heads = [h[-1] for h in hd]
    _hold_lift_carry(
        tl,
        fps,
        rng,
        stances,
        heads,
        c0,
        psi_o,
        np.r_[0.0, 0.0, lift],
        0.0,
        solo=False,
        pair_offsets=offsets_local,
        turn=turn,
        speed=speed,
        route=route,
    )
    return tl, grasps


def play(skels: list[Skeleton], tl: Timeline, grasps, fps: float):
    """Realise every person of a timeline: body positions and rotations, and the object."""
    xy, heading, hold, obj_pos, obj_yaw = tl.arrays()
    obj_rot = yaw_matrix(obj_yaw)
    bodies = []
    for i, skel in enumerate(skels):
        pole = SIDE_GRASP_ELBOWS if len(skels) == 1 else END_GRASP_ELBOWS
        track = PersonTrack(xy[i], heading[i], hold, tuple(grasps[i]), pole)
        try:
            bodies.append(realize(skel, track, obj_pos, obj_rot, fps))
        except ValueError as exc:
            raise ScriptError(str(exc)) from exc
    return bodies, obj_pos, obj_rot, hold
