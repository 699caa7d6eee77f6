"""The embedded synthetic dataset: kinematic clips of one or two people carrying objects.

Deterministic by seed. Clips can be made on any body shape (to imitate directly with the
simulated agent, whose shape is the default) and come by default on five distinct subject
shapes, so that retargeting has real work to do.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sb3_synagent import __version__
from sb3_synagent.body.kinematics import Skeleton, angles_from_world
from sb3_synagent.body.skeleton import BODY_NAMES
from sb3_synagent.common.provenance import provenance
from sb3_synagent.common.rotations import matrix_to_quat
from sb3_synagent.motion.clip import AgentMotion, Clip
from sb3_synagent.motion.contacts import labels_from_distance, surface_distances
from sb3_synagent.motion.dataset import Dataset, dataset_writer
from sb3_synagent.motion.synthetic.scenes import (
    Route,
    ScriptError,
    pair_script,
    play,
    solo_script,
)
from sb3_synagent.objects.catalogue import CATALOGUE, make_object

log = logging.getLogger(__name__)

#: Five subject shapes (see :data:`sb3_synagent.body.shape.SHAPE_COMPONENTS`): tall and long
#: legged, short and broad, long armed, narrow, stocky.
SUBJECT_SHAPES: dict[str, tuple[float, ...]] = {
    "subj_tall": (2.5, 1.0, 0.5, 0.0, 0.5, 0.0, -0.5, 0.5, 1.0, 0.0),
    "subj_short": (-2.5, -0.5, 0.0, -0.5, 1.0, 1.0, 1.0, -0.5, -1.0, 0.5),
    "subj_longarm": (0.5, -1.0, 0.0, 2.0, 0.0, -0.5, 0.0, 0.5, 0.0, -0.5),
    "subj_narrow": (0.0, 0.5, 1.0, 0.5, -2.0, -1.5, -1.5, 0.0, 0.5, 0.0),
    "subj_stocky": (-1.0, -1.5, -1.0, -1.0, 1.5, 2.0, 2.5, 0.0, -0.5, 1.0),
}
AGENT_SUBJECT = "agent"

SOLO_OBJECTS: tuple[str, ...] = (
    "box_small",
    "box_medium",
    "box_flat",
    "plasticbox",
    "bucket_small",
    "bucket_large",
    "trashcan",
    "woodchair",
    "stool",
    "monitor",
    "suitcase",
)
PAIR_OBJECTS: tuple[str, ...] = (
    "table_large",
    "table_coffee",
    "box_long",
    "table_small",
    "box_large",
    "table_round",
)
DEFAULT_FPS = 30.0


def _agent(
    skel: Skeleton,
    pos: np.ndarray,
    rot: np.ndarray,
    shape: np.ndarray,
    obj_pos: np.ndarray,
    obj_quat: np.ndarray,
    points: np.ndarray,
) -> AgentMotion:
    labels = labels_from_distance(surface_distances(pos, obj_pos, obj_quat, points))
    return AgentMotion(
        BODY_NAMES,
        pos,
        matrix_to_quat(rot),
        labels,
        angles_from_world(skel, rot),
        "synagent",
        np.asarray(shape, float),
    )


def make_clip(
    name: str,
    object_name: str,
    shapes: Sequence[Sequence[float]],
    seed: int,
    fps: float = DEFAULT_FPS,
    subset: str = "default",
    turn: float | None = None,
    carry_speed: float | None = None,
    backward: bool = False,
    route: Route | None = None,
    people: Sequence[str] | None = None,
) -> Clip:
    """One synthetic clip: a solo carry for one shape, a joint carry for two.

    :param turn: the carry's change of heading in radians (+ to the left); None draws it from
        the seed. Clips of one seed and other turns share everything up to the carry.
    :param carry_speed: the carry's walking speed in m/s (None: the scripts' default)
    :param backward: a solo carry walked backwards (as the front carrier of a pair walks)
    :param route: a two-person carry along this :class:`~.scenes.Route` (straight, turn at a
        radius, straight, a held stop) instead of the drawn curve
    :param people: the subjects' names, one per shape, recorded in the clip's ``meta``
        (``people``: what groups a pair's clips, e.g. one teacher per pair)

    :raises ScriptError: when the object cannot be carried that way by those bodies
    """
    rng = np.random.default_rng(seed)
    asset = make_object(object_name)
    skels = [Skeleton.from_shape(np.asarray(s, float), "full") for s in shapes]
    if route is not None and (len(skels) != 2 or turn is not None):
        raise ValueError("a route is a two-person carry's, in place of a turn")
    if len(skels) == 1:
        tl, grasps = solo_script(skels[0], asset, rng, fps, turn, carry_speed, backward)
    elif backward:
        raise ValueError("backward is a solo carry's option: a pair's front carrier walks so")
    elif len(skels) == 2:
        tl, grasps = pair_script((skels[0], skels[1]), asset, rng, fps, turn, carry_speed, route)
    else:
        raise ValueError(f"synthetic clips have 1 or 2 people, got {len(skels)}")
    bodies, obj_pos, obj_rot, _ = play(skels, tl, grasps, fps)
    obj_quat = matrix_to_quat(obj_rot)
    agents = [
        _agent(s, p, r, s.shape, obj_pos, obj_quat, asset.surface_points)
        for s, (p, r) in zip(skels, bodies)
    ]
    return Clip(
        name,
        fps,
        agents,
        object_name,
        obj_pos,
        obj_quat,
        subset,
        {
            "source": "synthetic",
            "seed": int(seed),
            "generator": __version__,
            "script": "solo_carry" if len(skels) == 1 else "pair_carry",
            **({} if turn is None else {"turn": float(turn)}),
            **({} if carry_speed is None else {"carry_speed": float(carry_speed)}),
            **({"backward": True} if backward else {}),
            **({} if route is None else {"route": route.spec()}),
            **({} if people is None else {"people": list(people)}),
        },
    )


class _Job(NamedTuple):
    """One clip to make: its name pattern (``{obj}`` filled in), the bodies' shapes, the
    subset (the subject's name, or ``pair``), the candidate (object, seed) pairs tried in turn
    until one can be played, the carry's turn (radians; None: drawn) and speed (m/s; None: the
    default), whether it is walked backwards, its route and the subjects' names."""

    pattern: str
    shapes: list
    subset: str
    candidates: list[tuple[str, int]]
    turn: float | None
    speed: float | None
    backward: bool
    route: Route | None = None
    people: tuple[str, ...] = ()


def synthesize(
    out: str | Path,
    seed: int = 0,
    subjects: Sequence[str] | None = None,
    solo_per_subject: int = 3,
    pairs: int = 4,
    agent_shape: Sequence[float] | None = None,
    fps: float = DEFAULT_FPS,
    progress: bool = False,
    solo_objects: Sequence[str] | None = None,
    overwrite: bool = False,
    pair_objects: Sequence[str] | None = None,
    branches: Sequence[float] | None = None,
    branch_speeds: Sequence[float] | None = None,
    solo_backward: bool = False,
    routes: Sequence[Route | str] | None = None,
) -> Dataset:
    """Write a synthetic dataset to ``out`` (built aside and moved into place at the end:
    :func:`~sb3_synagent.motion.dataset.dataset_writer`).

    :param subjects: names from :data:`SUBJECT_SHAPES` and/or ``"agent"`` (the simulated
        agent's own shape, ``agent_shape``, default the template); all five subjects if None
    :param solo_per_subject: solo clips per subject (each with a different object)
    :param pairs: two-person clips (subjects paired in turn)
    :param solo_objects: objects of the solo clips (default :data:`SOLO_OBJECTS`)
    :param overwrite: replace a dataset of ours already in ``out``
    :param pair_objects: objects of the two-person clips, tried in turn (default
        :data:`PAIR_OBJECTS`)
    :param branches: carry turns in degrees (+ to the left): every two-person clip becomes one
        clip per turn, named ``..._turn+030``, identical up to its carry (one start state, many
        routes: what makes a trajectory-conditioned student read its condition)
    :param branch_speeds: carry speeds in m/s: likewise one clip per speed (``..._v075`` for
        0.75 m/s), with ``branches`` one per turn and speed
    :param solo_backward: every solo carry walked backwards (named ``..._back_000``), as the
        front carrier of a two-person carry walks; forward ones are the default
    :param routes: carry routes (:class:`~.scenes.Route`, or their
        ``IN,TURN,RADIUS,OUT[,HOLD[,ACCEL]]`` specs): every two-person clip becomes one clip
        per route (and per speed of ``branch_speeds``), identical up to its carry, named by the
        route (``..._s150t+090r100s100h10``); instead of ``branches``
    """
    subjects = list(subjects) if subjects is not None else list(SUBJECT_SHAPES)
    shapes: dict[str, tuple[float, ...]] = {}
    for s in subjects:
        if s == AGENT_SUBJECT:
            shapes[s] = tuple(agent_shape) if agent_shape is not None else (0.0,) * 10
        elif s in SUBJECT_SHAPES:
            shapes[s] = SUBJECT_SHAPES[s]
        else:
            raise KeyError(f"unknown subject '{s}'; known: {', '.join(SUBJECT_SHAPES)}, agent")
    solo_pool = _known(solo_objects, SOLO_OBJECTS, "solo carry object")
    pair_pool = _known(pair_objects, PAIR_OBJECTS, "two-person carry object")
    if routes is not None and branches is not None:
        raise ValueError("routes and branches both set a two-person carry's path: give one")
    paths: list[Route | None] = [None]
    if routes is not None:
        given = [r if isinstance(r, Route) else Route.parse(r) for r in routes]
        names = [r.suffix() for r in given]
        paths = list(given)
        if not paths or len(set(names)) != len(names):
            raise ValueError(f"routes must be distinct and at least one, got {list(routes)}")
    turns = _distinct(branches, "branches", "turns in degrees")
    speeds = _distinct(branch_speeds, "branch_speeds", "speeds in m/s")
    if any(v is not None and v <= 0 for v in speeds):
        raise ValueError(f"branch_speeds must be positive, got {list(speeds)}")
    suffixes = [_branch_suffix(t, v) for t in turns for v in speeds]
    if len(set(suffixes)) != len(suffixes):
        raise ValueError(
            f"branches {branches} / branch_speeds {branch_speeds} give clips of one name "
            "(turns are named by whole degrees, speeds by cm/s): make them differ by more"
        )
    rng = np.random.default_rng(seed)
    jobs: list[_Job] = []
    back = "_back" if solo_backward else ""
    for s in subjects:
        order = rng.permutation(solo_pool)
        seeds = rng.integers(0, 2**31 - 1, size=len(order))
        for j in range(min(solo_per_subject, len(order))):
            cands = [(str(o), int(sd)) for o, sd in zip(np.roll(order, -j), np.roll(seeds, -j))]
            name = f"{s}_{{obj}}{back}_{j:03d}"
            jobs.append(_Job(name, [shapes[s]], s, cands, None, None, solo_backward, None, (s,)))
    for k in range(pairs if subjects else 0):
        a, b = subjects[k % len(subjects)], subjects[(k + 1) % len(subjects)]
        order = np.roll(np.array(pair_pool), -k)
        seeds = rng.integers(0, 2**31 - 1, size=len(order))
        cands = [(str(o), int(sd)) for o, sd in zip(order, seeds)]
        for t in turns:
            for v in speeds:
                for route in paths:
                    suffix = (route.suffix() if route else "") + _branch_suffix(t, v)
                    name = f"pair_{a}_{b}_{{obj}}_{k:03d}" + suffix
                    rad = None if t is None else float(np.radians(t))
                    pair = [shapes[a], shapes[b]]
                    jobs.append(_Job(name, pair, "pair", cands, rad, v, False, route, (a, b)))
    with dataset_writer(out, overwrite) as root:
        ds = Dataset.create(
            root,
            name=Path(out).name,
            description="synthetic carry clips",
            created_by=provenance(
                generator="sb3_synagent.motion.synthetic",
                seed=seed,
                subjects={s: list(v) for s, v in shapes.items()},
                solo_per_subject=solo_per_subject,
                pairs=pairs,
                fps=fps,
                solo_objects=list(solo_pool),
                # recorded only where given: default manifests stay as they were
                **({"pair_objects": list(pair_pool)} if pair_objects else {}),
                **({"branches": turns} if branches is not None else {}),
                **({"branch_speeds": speeds} if branch_speeds is not None else {}),
                **({"solo_backward": True} if solo_backward else {}),
                **({"routes": [r.spec() for r in paths if r]} if routes is not None else {}),
            ),
        )
        _play_jobs(ds, jobs, fps, progress)
        ds.save()
    return Dataset.load(out)


def _distinct(values: Sequence[float] | None, field: str, what: str) -> list[float | None]:
    """``[None]`` where ``values`` is None, else the values, checked distinct and non-empty."""
    if values is None:
        return [None]
    if not len(values) or len(set(values)) != len(values):
        raise ValueError(f"{field} must be distinct {what}, got {list(values)}")
    return [float(v) for v in values]


def _branch_suffix(turn: float | None, speed: float | None) -> str:
    """``_turn+045`` / ``_v075`` (0.75 m/s) / both, or ``""`` for a clip with neither."""
    return ("" if turn is None else f"_turn{turn:+04.0f}") + (
        "" if speed is None else f"_v{round(speed * 100):03d}"
    )


def _known(names: Sequence[str] | None, pool: tuple[str, ...], what: str) -> tuple[str, ...]:
    """``names`` (``pool`` if None or empty), each checked to be in ``pool``."""
    chosen = tuple(names) if names else pool
    unknown = sorted(set(chosen) - set(pool))
    if unknown:
        raise KeyError(f"'{unknown[0]}' is not a {what}; known: {', '.join(pool)}")
    return chosen


def _play_jobs(ds: Dataset, jobs: list[_Job], fps: float, progress: bool) -> None:
    """Each job's first (object, seed) candidate that can be played, as a clip of ``ds``."""
    used: set[tuple[str, ...]] = set()
    items = jobs
    if progress:
        from tqdm import tqdm

        items = tqdm(jobs, desc="synth", unit="clip")
    for pattern, body_shapes, subset, cands, turn, speed, back, route, people in items:
        for obj, clip_seed in cands:
            key = (subset, obj) if subset != "pair" else (pattern, obj)
            if key in used:
                continue
            sub = subset if subset != "pair" else f"pair_{CATALOGUE[obj].category}"
            try:
                name = pattern.format(obj=obj)
                clip = make_clip(
                    name, obj, body_shapes, clip_seed, fps, sub, turn, speed, back, route, people
                )
            except ScriptError as exc:
                log.info("%s cannot be played with %s: %s", pattern, obj, exc)
                continue
            used.add(key)
            ds.add_object(obj, {"kind": "catalogue", "name": obj})
            ds.add_clip(clip)
            break
        else:
            log.warning("no object could be played for %s", pattern)
