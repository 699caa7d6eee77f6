"""The teacher bank: many frozen imitation policies, each slot labelled by its clip's teacher.

Stage II distils N Stage I policies (one per group of clips) into one base model; Stage III
distils the imitation policies into the cVAE. In both, a slot's label comes from the teacher
of the group its current clip belongs to (InterMimic routes a clip to its subject's teacher
the same way). Each teacher runs once per call on the rows routed to it, batched, never on
every slot; it reads the observation it was trained on, normalised with its own statistics
(:class:`~sb3_synagent.policies.frozen.PolicyActor`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from sb3_synagent.policies.frozen import PolicyActor


class TeacherBank:
    """:param teachers: group name -> its frozen teacher
    :param groups: group name -> the clip names it teaches (each clip in one group only)
    """

    def __init__(self, teachers: Mapping[str, PolicyActor], groups: Mapping[str, Sequence[str]]):
        if not teachers:
            raise ValueError("a teacher bank needs at least one teacher")
        unknown = sorted(set(groups) - set(teachers))
        if unknown:
            raise KeyError(f"groups {unknown} have no teacher (teachers: {sorted(teachers)})")
        self.names = list(teachers)
        self.teachers = [teachers[n] for n in self.names]
        self.route: dict[str, int] = {}
        for group, clips in groups.items():
            for clip in clips:
                if clip in self.route and self.names[self.route[clip]] != group:
                    raise ValueError(
                        f"clip '{clip}' is in groups '{self.names[self.route[clip]]}' and "
                        f"'{group}': a clip has one teacher"
                    )
                self.route[clip] = self.names.index(group)

    def __len__(self) -> int:
        return len(self.teachers)

    def teacher_of(self, clips: Sequence[str]) -> np.ndarray:
        """``(B,)`` the teacher index of each clip name."""
        try:
            return np.array([self.route[c] for c in clips], int)
        except KeyError as exc:
            raise KeyError(
                f"clip {exc.args[0]!r} belongs to no teacher's group (the bank teaches "
                f"{len(self.route)} clips of groups {self.names})"
            ) from None

    def labels(
        self, obs: np.ndarray, teacher: np.ndarray, state: np.ndarray | None = None
    ) -> np.ndarray:
        """``(B, A)`` each row's teacher's mean action for raw ``obs`` ``(B, D)`` (and the scene
        ``state`` ``(B, S)`` for teachers that read it); ``teacher`` ``(B,)`` indices."""
        if len(teacher) != len(obs) or (
            len(teacher) and not 0 <= teacher.min() <= teacher.max() < len(self)
        ):
            raise ValueError(
                f"need one teacher index in 0..{len(self) - 1} per row: {len(obs)} rows, "
                f"indices {sorted(set(np.asarray(teacher).tolist()))}"
            )
        out: np.ndarray | None = None
        for i, policy in enumerate(self.teachers):
            rows = np.flatnonzero(teacher == i)
            if not len(rows):
                continue
            act = policy.mean_actions(obs[rows], None if state is None else state[rows])
            if out is None:
                out = np.zeros((len(obs), act.shape[1]), np.float32)
            out[rows] = act
        if out is None:
            raise ValueError("no rows to label")
        return out
