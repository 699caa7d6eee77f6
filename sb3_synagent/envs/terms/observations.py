"""Observation terms: small pure functions of arrays, composed by name.

Every term maps an :class:`ObsContext` (the simulated state and the reference, ``N`` agents,
``B`` bodies) to an ``(N, D)`` block, in each agent's heading frame (origin at its root on the
ground plane, x along its facing direction, z up). ``OBSERVATION_TERMS`` lists them with their
widths; :func:`compose` gives the blocks named in a config side by side, in that order. Each
term is a compiled writer in :mod:`~sb3_synagent.envs.terms.obs_kernels`, and one compiled pass
runs all of a config's terms.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from sb3_synagent.common.rotations import quat_to_matrix
from sb3_synagent.envs.terms import obs_kernels as k
from sb3_synagent.envs.terms.goal import N_GOAL_POINTS

IG_DECAY = 5.0


@dataclass
class ObsContext:
    """What the observation terms read (world frame unless said otherwise).

    :param body_pos: ``(N, B, 3)``; ``body_quat``: ``(N, B, 4)``
    :param body_linvel: ``(N, B, 3)``; ``body_angvel``: ``(N, B, 3)``
    :param contact: ``(N, B)`` 0/1 simulated contact with the object
    :param object_pos: ``(3,)``; ``object_quat``: ``(4,)``; ``object_linvel``,
        ``object_angvel``: ``(3,)``
    :param ig: ``(N, B, 3)`` vectors body -> nearest object surface point
    :param ref_*: the same for the reference at the current step; ``next_*`` one step ahead
    :param traj: ``(T, 3)`` the next T target object positions (trajectory task)
    :param goal_points: ``(N, 18, 3)`` the goal task's points per agent (object box corners,
        target box corners, held point, standing point: :mod:`~sb3_synagent.envs.terms.goal`)
    :param body_mat: ``(N, B, 3, 3)``, ``object_mat``: ``(3, 3)`` (and ``next_*_mat``): the
        rotation matrices of the quaternions when the caller has them already (MuJoCo's
        ``xmat``, a precomputed reference); computed from the quaternions otherwise
    """

    body_pos: np.ndarray
    body_quat: np.ndarray
    body_linvel: np.ndarray
    body_angvel: np.ndarray
    contact: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray
    object_linvel: np.ndarray
    object_angvel: np.ndarray
    ig: np.ndarray
    ref_body_pos: np.ndarray | None = None
    ref_object_pos: np.ndarray | None = None
    ref_ig: np.ndarray | None = None
    next_body_pos: np.ndarray | None = None
    next_body_quat: np.ndarray | None = None
    next_object_pos: np.ndarray | None = None
    next_object_quat: np.ndarray | None = None
    next_ig: np.ndarray | None = None
    traj: np.ndarray | None = None
    goal_points: np.ndarray | None = None
    body_mat: np.ndarray | None = None
    object_mat: np.ndarray | None = None
    next_body_mat: np.ndarray | None = None
    next_object_mat: np.ndarray | None = None
    _mats: dict[str, np.ndarray] | None = None

    def mat(self, name: str) -> np.ndarray:
        """Rotation matrices of ``body`` / ``object`` / ``next_body`` / ``next_object``: the
        given ones, or computed from the quaternions once."""
        given = getattr(self, f"{name}_mat")
        if given is not None:
            return given
        self._mats = self._mats or {}
        if name not in self._mats:
            self._mats[name] = quat_to_matrix(getattr(self, f"{name}_quat"), unit=True)
        return self._mats[name]


@dataclass(frozen=True)
class ObsTerm:
    """One observation term: its writer's code, its width ``(per body, per trajectory point,
    fixed)`` and the context fields it needs beyond the simulated state."""

    code: int
    doc: str
    per_body: int = 0
    per_point: int = 0
    fixed: int = 0
    needs: tuple[str, ...] = ()

    def width(self, n_bodies: int, n_points: int) -> int:
        return self.per_body * n_bodies + self.per_point * n_points + self.fixed


OBSERVATION_TERMS: dict[str, ObsTerm] = {
    "body_pos": ObsTerm(
        k.BODY_POS, "body positions relative to the agent's root on the ground", per_body=3
    ),
    "body_rot": ObsTerm(k.BODY_ROT, "body orientations (first two matrix columns)", per_body=6),
    "body_vel": ObsTerm(k.BODY_VEL, "body linear velocities", per_body=3),
    "body_angvel": ObsTerm(k.BODY_ANGVEL, "body angular velocities", per_body=3),
    "contact": ObsTerm(k.CONTACT, "0/1 contact with the object", per_body=1),
    "object": ObsTerm(
        k.OBJECT, "object position, orientation (6), linear and angular velocity", fixed=15
    ),
    "ig": ObsTerm(
        k.IG, "encoded vectors from each body to the nearest object surface point", per_body=3
    ),
    "ref_body_pos": ObsTerm(
        k.REF_BODY_POS,
        "next reference body positions relative to the current simulated root",
        per_body=3,
        needs=("next_body_pos",),
    ),
    "ref_body_rot": ObsTerm(
        k.REF_BODY_ROT,
        "rotation from each simulated body to its next reference orientation",
        per_body=6,
        needs=("next_body_quat",),
    ),
    "ref_object": ObsTerm(
        k.REF_OBJECT,
        "next reference object position, and the rotation to it from the current",
        fixed=9,
        needs=("next_object_pos", "next_object_quat"),
    ),
    "ref_ig": ObsTerm(
        k.REF_IG,
        "the reference interaction graph one step ahead, encoded",
        per_body=3,
        needs=("next_ig",),
    ),
    "dev_body_pos": ObsTerm(
        k.DEV_BODY_POS,
        "simulated minus reference body positions (current step)",
        per_body=3,
        needs=("ref_body_pos",),
    ),
    "dev_object": ObsTerm(
        k.DEV_OBJECT,
        "simulated minus reference object position",
        fixed=3,
        needs=("ref_object_pos",),
    ),
    "dev_ig": ObsTerm(
        k.DEV_IG, "simulated minus reference interaction graph", per_body=3, needs=("ref_ig",)
    ),
    "trajectory": ObsTerm(
        k.TRAJECTORY,
        "the next T target object positions relative to each agent",
        per_point=3,
        needs=("traj",),
    ),
    "goal_points": ObsTerm(
        k.GOAL_POINTS,
        "the goal task's object box corners, target box corners, held and standing points",
        fixed=3 * N_GOAL_POINTS,
        needs=("goal_points",),
    ),
}
AGENT_TERMS = ("body_pos", "body_rot", "body_vel", "body_angvel", "contact")
OBJECT_TERMS = ("object", "ig")
IMITATION_OBS = (
    AGENT_TERMS
    + OBJECT_TERMS
    + (
        "ref_body_pos",
        "ref_body_rot",
        "ref_object",
        "ref_ig",
        "dev_body_pos",
        "dev_object",
        "dev_ig",
    )
)
TRAJECTORY_OBS = AGENT_TERMS + OBJECT_TERMS + ("trajectory",)
#: the CooHOI-style goal task: no interaction graph, only the final target
GOAL_OBS = AGENT_TERMS + ("object", "goal_points")

_MATRICES = ("body", "object", "next_body", "next_object")
# the context arrays of the compiled pass after the simulated state, their ndim, and the
# terms that read them (an empty stand-in goes where no named term does)
_OPTIONAL = (
    ("body", 4, (k.BODY_ROT, k.REF_BODY_ROT)),
    ("object", 2, (k.OBJECT, k.REF_OBJECT)),
    ("ref_body_pos", 3, (k.DEV_BODY_POS,)),
    ("ref_object_pos", 1, (k.DEV_OBJECT,)),
    ("ref_ig", 3, (k.DEV_IG,)),
    ("next_body_pos", 3, (k.REF_BODY_POS,)),
    ("next_body", 4, (k.REF_BODY_ROT,)),
    ("next_object_pos", 1, (k.REF_OBJECT,)),
    ("next_object", 2, (k.REF_OBJECT,)),
    ("next_ig", 3, (k.REF_IG,)),
    ("traj", 2, (k.TRAJECTORY,)),
    ("goal_points", 3, (k.GOAL_POINTS,)),
)
_EMPTY = {1: np.zeros(0), 2: np.zeros((0, 3)), 3: np.zeros((0, 0, 3)), 4: np.zeros((0, 0, 3, 3))}


@functools.lru_cache(maxsize=64)
def _plan(names: tuple[str, ...]) -> tuple[list[ObsTerm], np.ndarray, tuple[bool, ...]]:
    """The terms of ``names``, their codes and which optional arrays they read."""
    unknown = [n for n in names if n not in OBSERVATION_TERMS]
    if unknown:
        raise KeyError(
            f"unknown observation term '{unknown[0]}'; known: {', '.join(OBSERVATION_TERMS)}"
        )
    terms = [OBSERVATION_TERMS[n] for n in names]
    codes = {t.code for t in terms}
    used = tuple(bool(codes & set(readers)) for _, _, readers in _OPTIONAL)
    return terms, np.array([t.code for t in terms], np.int64), used


def layout(names: tuple[str, ...], n_bodies: int, n_points: int) -> dict[str, tuple[int, int]]:
    """Each named term's ``[start, stop)`` columns in :func:`compose`'s output."""
    terms, _, _ = _plan(tuple(names))
    out, start = {}, 0
    for name, term in zip(names, terms):
        stop = start + term.width(n_bodies, n_points)
        out[name] = (start, stop)
        start = stop
    return out


def _present(ctx: ObsContext, name: str) -> bool:
    if name in ("next_body_quat", "next_object_quat"):
        name = name[:-5] + "_mat" if getattr(ctx, name) is None else name
    return getattr(ctx, name) is not None


def compose(ctx: ObsContext, names: tuple[str, ...], dtype=np.float32) -> np.ndarray:
    """``(N, D)`` concatenation of the named terms, in one compiled pass."""
    terms, codes, used = _plan(tuple(names))
    missing = sorted({f for t in terms for f in t.needs if not _present(ctx, f)})
    if missing:
        raise ValueError(
            f"observation terms {list(names)} need '{missing[0]}' in the context "
            "(the reference of the imitation task, or the trajectory)"
        )
    n, b = ctx.body_pos.shape[:2]
    n_points = 0 if ctx.traj is None else len(ctx.traj)
    widths = np.array([t.width(b, n_points) for t in terms], np.int64)
    out = np.empty((n, int(widths.sum())), dtype)
    optional = [
        (ctx.mat(name) if name in _MATRICES else getattr(ctx, name)) if use else _EMPTY[ndim]
        for (name, ndim, _), use in zip(_OPTIONAL, used)
    ]
    body_mat, object_mat, *rest = optional
    k.compose(  # type: ignore[call-arg]
        codes,
        widths,
        out,
        ctx.body_pos,
        ctx.body_quat,
        body_mat,
        ctx.body_linvel,
        ctx.body_angvel,
        ctx.contact,
        ctx.object_pos,
        object_mat,
        ctx.object_linvel,
        ctx.object_angvel,
        ctx.ig,
        *rest,
        IG_DECAY,
    )
    return out
