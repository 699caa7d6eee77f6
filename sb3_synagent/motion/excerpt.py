"""Short excerpts of clips around the moment the object leaves the ground.

Small training runs (the ``tiny`` configurations) imitate a few seconds of motion where the
object really moves; :func:`excerpt_dataset` writes such a dataset from any native one.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from sb3_synagent.motion.clip import Clip
from sb3_synagent.motion.dataset import Dataset, dataset_writer


def lift_onset(clip: Clip, rise: float = 0.02) -> int | None:
    """First frame where the object is ``rise`` metres above its height at frame 0, or None
    when it never is (the object is pushed or not moved)."""
    up = np.flatnonzero(clip.object_pos[:, 2] - clip.object_pos[0, 2] > rise)
    return int(up[0]) if len(up) else None


def excerpt(clip: Clip, seconds: float, lead: float = 1.0, rise: float = 0.02) -> Clip | None:
    """``seconds`` of ``clip`` starting ``lead`` seconds before its lift onset (moved later if
    the clip ends sooner), or None for a clip whose object is never lifted."""
    onset = lift_onset(clip, rise)
    if onset is None:
        return None
    length = int(round(seconds * clip.fps)) + 1
    if length > clip.n_frames:
        return clip
    start = max(0, min(onset - int(round(lead * clip.fps)), clip.n_frames - length))
    part = clip.frames(start, start + length)
    meta = {
        **clip.meta,
        "excerpt": {"from": clip.name, "start": start, "stop": start + length, "lift_onset": onset},
    }
    return Clip(
        part.name,
        part.fps,
        part.agents,
        part.object_name,
        part.object_pos,
        part.object_quat,
        part.subset,
        meta,
    )


def excerpt_dataset(
    src: str | Path,
    out: str | Path,
    seconds: float,
    lead: float = 1.0,
    rise: float = 0.02,
    subsets: list[str] | None = None,
    max_agents: int | None = None,
    overwrite: bool = False,
) -> tuple[Dataset, list[str]]:
    """Write the excerpts of ``src``'s clips (optionally only ``subsets`` and clips of at most
    ``max_agents`` people) into a new dataset ``out`` (built aside, moved into place at the
    end); returns it and the skipped clips' reasons."""
    source = Dataset.load(src)
    skipped = []
    with dataset_writer(out, overwrite) as root:
        dest = Dataset.create(
            root,
            name=Path(out).name,
            description=f"{seconds:g} s lift excerpts of {source.name}",
            created_by={
                "excerpt": {"source": str(src), "seconds": seconds, "lead": lead, "rise": rise}
            },
        )
        if (source.root / "objects").is_dir():
            shutil.copytree(source.root / "objects", dest.root / "objects", dirs_exist_ok=True)
        for entry in source.clips:
            if subsets and entry.subset not in subsets:
                continue
            if max_agents is not None and entry.n_agents > max_agents:
                continue
            part = excerpt(source.clip(entry.name), seconds, lead, rise)
            if part is None:
                skipped.append(f"{entry.name}: object never rises {rise * 100:g} cm")
                continue
            dest.add_object(part.object_name, source.objects[part.object_name])
            dest.add_clip(part)
        if not dest.clips:
            raise ValueError(
                f"{src}: no clip to excerpt (every one skipped: "
                f"{'; '.join(skipped) or 'none selected'}); nothing was written"
            )
        dest.save()
    return Dataset.load(out), skipped
