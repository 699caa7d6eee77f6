"""What every stage driver shares: its runs trained or resumed in order, and the fingerprints
of the dataset and the teachers a stage folder was made from (a rerun with others is
refused)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from sb3_synagent.callbacks.checkpoint import latest_checkpoint
from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.training.run import train


def train_or_resume(run_dir: Path, **kwargs: Any) -> Path:
    """A finished run as it is, a started one resumed, else a new one."""
    if (run_dir / "final.zip").exists():
        return run_dir
    if latest_checkpoint(run_dir, warn=False) is not None:
        return train(resume_run=run_dir, **{k: v for k, v in kwargs.items() if k != "init"})
    if run_dir.exists() and any(run_dir.iterdir()):
        shutil.rmtree(run_dir)  # killed before its first checkpoint: start it again
    return train(run_dir=run_dir, **kwargs)


def subset_groups(entries, per_subset: bool) -> dict[str, list[str]]:
    """Group name -> clip names of manifest ``entries``: one group per subset, or ``all``."""
    if not per_subset:
        return {"all": [e.name for e in entries]}
    groups: dict[str, list[str]] = {}
    for e in entries:
        groups.setdefault(e.subset, []).append(e.name)
    return groups


def teacher_records(teachers) -> list[dict[str, Any]]:
    """What a distillation stage's fingerprint holds of its teachers (``TeacherRun`` s): name,
    run folder, clips and the SHA-256 of the weights (retrained teachers: another stage)."""
    from sb3_synagent.common.io import file_sha256
    from sb3_synagent.training.runs import RunInfo

    return [
        {
            "name": t.name,
            "run": str(t.run.resolve()),
            "clips": list(t.clips),
            "weights_sha256": file_sha256(RunInfo.read(t.run).model_path()),
        }
        for t in teachers
    ]


def dataset_fingerprint(dataset: Path) -> str:
    """SHA-256 of what a dataset's manifest says of its content (every clip's row, the
    objects, how it was made), leaving out when and from which command line it was made: the
    same dataset made again has the same fingerprint, another seed or recipe another."""
    import hashlib

    ds = Dataset.load(dataset)
    made = {
        k: v
        for k, v in ds.created_by.items()
        if k not in ("created", "command", "git_revision", "version")
    }
    text = json.dumps(
        {"clips": [e.to_json() for e in ds.clips], "objects": ds.objects, "created_by": made},
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(text.encode()).hexdigest()


def scene_teacher_bank(runs, env_id: str, env_kwargs: dict[str, Any], device: str, space=None):
    """The :class:`~sb3_synagent.policies.teachers.TeacherBank` of the teachers ``runs`` for
    students on ``env_id``'s slots (one scene made to read its spaces, then closed); every
    teacher's weights are read, so a teacher that does not fit is named now. ``space(scene,
    n_agents)``: the slot space the teachers read (default: the scene's slots)."""
    from sb3_synagent.envs import make_scene
    from sb3_synagent.envs.config import ActionConvention
    from sb3_synagent.training.teachers import teacher_bank
    from sb3_synagent.wrappers.selfplay import slot_space

    scene = make_scene(env_id, **env_kwargs)
    try:
        config = scene.config
        slots = slot_space(scene) if space is None else space(scene, config.n_agents)
        return teacher_bank(
            runs,
            slots,
            scene.action_space(scene.possible_agents[0]),
            config.n_agents,
            ActionConvention.of(config),
            device,
        )
    finally:
        scene.close()
