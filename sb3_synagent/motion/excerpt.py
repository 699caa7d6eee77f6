"""Short excerpts of clips around the moment the object leaves the ground.

Small training runs (the ``tiny`` configurations) imitate a few seconds of motion where the
object really moves; :func:`excerpt_dataset` writes such a dataset from any native one. An
excerpt may also end where the object starts its way back to the ground
(:func:`set_down_onset`), for tasks that carry and hold but never put down.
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


def set_down_onset(clip: Clip, onset: int, rise: float = 0.02, drop: float = 0.05) -> int | None:
    """After a lift at frame ``onset``: the first frame of the object's way back to the ground,
    where it is first more than ``drop`` metres below its carried height (the median height
    between the lift's top and the landing), on its first descent after the lift to within
    ``rise`` of its height at frame 0; None when it is not put back on the ground (set on a
    table, still carried at the clip's end)."""
    z = clip.object_pos[:, 2] - clip.object_pos[0, 2]
    top = onset + int(np.argmax(z[onset:] >= 0.5 * z[onset:].max()))
    landed = np.flatnonzero(z[top:] <= rise)
    if not len(landed):  # z[top] > rise (the lift onset's), so a landing comes after top
        return None
    land = top + int(landed[0])
    carried = float(np.median(z[top:land]))
    high = np.flatnonzero(z[top:land] >= carried - drop)
    return top + int(high[-1]) + 1


def excerpt(
    clip: Clip,
    seconds: float,
    lead: float = 1.0,
    rise: float = 0.02,
    before_set_down: bool = False,
) -> Clip | None:
    """``seconds`` of ``clip`` starting ``lead`` seconds before its lift onset (moved later if
    the clip ends sooner), with ``before_set_down`` ending sooner where the object starts its
    way back to the ground (:func:`set_down_onset`); None for a clip whose object is never
    lifted, or (``before_set_down``) set down again before the excerpt would start."""
    onset = lift_onset(clip, rise)
    if onset is None:
        return None
    length = int(round(seconds * clip.fps)) + 1
    down = set_down_onset(clip, onset, rise) if before_set_down else None
    if length > clip.n_frames and down is None:
        return clip
    if length > clip.n_frames:
        start, stop = 0, clip.n_frames
    else:
        start = max(0, min(onset - int(round(lead * clip.fps)), clip.n_frames - length))
        stop = start + length
    window = {"from": clip.name, "start": start, "stop": stop, "lift_onset": onset}
    if down is not None:
        if down <= start + 1:
            return None
        stop = min(stop, down)
        window.update(stop=stop, set_down_onset=down)
    part = clip.frames(start, stop)
    meta = {**clip.meta, "excerpt": window}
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
    before_set_down: bool = False,
) -> tuple[Dataset, list[str]]:
    """Write the excerpts of ``src``'s clips (optionally only ``subsets`` and clips of at most
    ``max_agents`` people; with ``before_set_down`` each ending where its object starts back
    to the ground) into a new dataset ``out`` (built aside, moved into place at the end);
    returns it and the skipped clips' reasons."""
    source = Dataset.load(src)
    skipped = []
    how = {"source": str(src), "seconds": seconds, "lead": lead, "rise": rise}
    if before_set_down:  # recorded only when set, so earlier datasets keep their fingerprint
        how["before_set_down"] = True
    with dataset_writer(out, overwrite) as root:
        dest = Dataset.create(
            root,
            name=Path(out).name,
            description=f"{seconds:g} s lift excerpts of {source.name}",
            created_by={"excerpt": how},
        )
        if (source.root / "objects").is_dir():
            shutil.copytree(source.root / "objects", dest.root / "objects", dirs_exist_ok=True)
        for entry in source.clips:
            if subsets and entry.subset not in subsets:
                continue
            if max_agents is not None and entry.n_agents > max_agents:
                continue
            clip = source.clip(entry.name)
            part = excerpt(clip, seconds, lead, rise, before_set_down)
            if part is None:
                why = f"object never rises {rise * 100:g} cm"
                if lift_onset(clip, rise) is not None:
                    why = "object set down again before the excerpt's start"
                skipped.append(f"{entry.name}: {why}")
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
