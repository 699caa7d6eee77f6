"""Teachers from finished runs: each a frozen policy with its own observation statistics.

A teacher is named by what was given: a Stage I folder (``stage1.json``) gives one teacher
per group, its duo run, named ``<folder>/<group>`` and teaching the group's kept clips; a run
folder gives one teacher named after the folder, teaching the clips its ``env_kwargs`` name
(all of its dataset's when it names none); a shipped imitation model (``pretrained:<name>``,
which records no clips) teaches every clip of the stage's own dataset with as many people
as it was trained on (one, for a duplicated scene). A teacher is an
imitation policy: a trajectory- or goal-task run (a Stage III student, the CooHOI-style
baseline) is refused.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from gymnasium import spaces

from sb3_synagent.envs.config import ActionConvention
from sb3_synagent.envs.registry import SCENES
from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.policies.frozen import ObsNormalizer, PolicyActor
from sb3_synagent.policies.teachers import TeacherBank
from sb3_synagent.training.runs import RunInfo, build_policy


@dataclass(frozen=True)
class TeacherRun:
    """A teacher's name, run folder and the clips it teaches; ``solo``: the one-agent run of
    its Stage I group (the InterMimic-style baseline), None for a bare run folder."""

    name: str
    run: Path
    clips: tuple[str, ...]
    solo: Path | None = None


def teacher_runs(
    paths: Sequence[str | Path], dataset: str | Path | None = None
) -> list[TeacherRun]:
    """The teachers the given folders (or ``pretrained:<name>``) hold (see the module's
    text); names must not repeat. ``dataset``: the stage's dataset, whose clips a shipped
    model teaches."""
    from sb3_synagent.training.pretrained import PREFIX

    found: list[TeacherRun] = []
    for given in paths:
        path = Path(given)
        if str(given).startswith(PREFIX):
            found.append(_shipped_teacher(str(given), dataset))
            continue
        summary = path / "stage1.json"
        if summary.exists():
            groups = json.loads(summary.read_text()).get("groups") or {}
            if not groups:
                raise ValueError(f"{summary}: field 'groups' is empty (the stage did not finish)")
            for group, g in groups.items():
                # the runs lie in the folder's own layout (<folder>/<group>/<run>): found from
                # there, not from the paths recorded, which were relative to where it was made
                duo, solo = (path / group / Path(g[k]).name for k in ("duo", "solo"))
                found.append(TeacherRun(f"{path.name}/{group}", duo, tuple(g["kept"]), solo))
            continue
        info = _imitation_run(path)
        clips = info.env_kwargs.get("clips")
        if not clips:
            clips = [e.name for e in Dataset.load(info.env_kwargs["dataset"]).clips]
        found.append(TeacherRun(info.root.name, info.root, tuple(clips)))
    names = [t.name for t in found]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"teachers {repeated} given twice (each teacher once)")
    return found


def _imitation_run(path: str | Path) -> RunInfo:
    info = RunInfo.read(path)
    task = SCENES[info.env_id]["task"]
    if task != "imitation":
        raise ValueError(
            f"{path}: a {task}-task run ({info.env_id}) cannot teach: a teacher is an imitation "
            "policy (a Stage I folder, or a Stage I/II run folder, or pretrained:stage1-tiny)"
        )
    return info


def _shipped_teacher(spec: str, dataset: str | Path | None) -> TeacherRun:
    info = _imitation_run(spec)
    if dataset is None:
        raise ValueError(
            f"{spec}: a shipped model records no clips; it teaches the stage's dataset's, "
            "and none was given"
        )
    scene = SCENES[info.env_id]  # the clips of its people: one person (duplicated or alone)
    people = 1 if scene.get("duplicate") or scene["n_agents"] == 1 else scene["n_agents"]
    clips = tuple(e.name for e in Dataset.load(dataset).clips if e.n_agents == people)
    if not clips:
        raise ValueError(
            f"{spec}: {dataset} has no {people}-person clips for it to teach ({info.env_id})"
        )
    return TeacherRun(info.root.name, info.root, clips)


def frozen_from_run(
    run: str | Path,
    slot_space: spaces.Dict,
    action_space: spaces.Box,
    n_agents: int,
    student: ActionConvention | None = None,
    device: str = "auto",
) -> PolicyActor:
    """The run's policy frozen, for students acting on self-play slots of ``slot_space``: a
    self-play run reads the slot's Dict, a one-agent run the slot's own observation (without
    the ``n_agents`` id columns); its actions marked for conversion where its action mode or
    scales differ from the ``student``'s."""
    from sb3_synagent.training.devices import resolve_device

    device = resolve_device(device)
    info = RunInfo.read(run)
    own_convention = info.action_convention()
    own = slot_space["obs"]
    width = int(np.prod(own.shape or ())) - n_agents
    if SCENES[info.env_id]["n_agents"] == 1:
        obs_space: spaces.Space = spaces.Box(-np.inf, np.inf, (width,), np.float32)
        key, ids = "", n_agents
    else:
        obs_space, key, ids = slot_space, "obs", 0
    try:
        policy = build_policy(info, obs_space, action_space)
    except RuntimeError as exc:  # weights of other shapes: another body or observation
        raise ValueError(
            f"{info.root}: its policy does not fit the student's scene (another body, hands or "
            f"observation?): {str(exc).splitlines()[0]}"
        ) from None
    stats = info.normalizer_path()
    normalizer = ObsNormalizer.load(stats, key) if stats is not None else None
    convention = None if student in (None, own_convention) else own_convention
    return PolicyActor(policy, normalizer, info.root.name, convention, ids, device)  # type: ignore[arg-type]


def teacher_bank(
    runs: Sequence[TeacherRun],
    slot_space: spaces.Dict,
    action_space: spaces.Box,
    n_agents: int,
    student: ActionConvention,
    device: str = "auto",
) -> TeacherBank:
    """The bank of these teachers for students on ``slot_space`` acting by ``student``'s
    convention (a teacher of another action mode or scale is converted at each step: its PD
    targets handed over as the student's actions)."""
    return TeacherBank(
        {
            t.name: frozen_from_run(t.run, slot_space, action_space, n_agents, student, device)
            for t in runs
        },
        {t.name: list(t.clips) for t in runs},
    )
