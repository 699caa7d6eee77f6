"""Several datasets as one, or one dataset's chosen clips: every clip and object needed, in a
new dataset folder.

Stage II distils teachers of one- and two-person clips of several recipes, and Stage III
trains on every teacher's clips: each stage reads one dataset. Clip files are copied as they
are (byte for byte); a clip name in two sources, or an object name with two different
definitions (or two different files under ``objects/``), is an error naming both sources and
nothing is written. The manifest's ``created_by`` records the sources (their folders and
``created_by``), so the merged folder's fingerprint changes with any of them.
:func:`select_clips` writes the named clips of one dataset the same way (``synagent data
filter`` keeps those that open-loop PD tracking holds).
"""

from __future__ import annotations

import filecmp
import shutil
from collections.abc import Sequence
from pathlib import Path

from sb3_synagent.motion.dataset import ClipEntry, Dataset, dataset_writer


def merge_datasets(
    sources: Sequence[str | Path], out: str | Path, overwrite: bool = False
) -> Dataset:
    """Write the union of ``sources`` into a new dataset ``out``; returns it."""
    if len(sources) < 2:
        raise ValueError("merge needs at least two datasets")
    loaded = [Dataset.load(s) for s in sources]
    owner: dict[str, Path] = {}
    objects: dict[str, tuple[dict, Path]] = {}
    for ds in loaded:
        for entry in ds.clips:
            if entry.name in owner:
                raise ValueError(
                    f"clip '{entry.name}' is in both {owner[entry.name]} and {ds.root}: "
                    "clip names must be unique across merged datasets"
                )
            owner[entry.name] = ds.root
        for name, spec in ds.objects.items():
            if name in objects and objects[name][0] != spec:
                raise ValueError(
                    f"object '{name}' is defined differently in {objects[name][1]} and "
                    f"{ds.root} ('objects' of their dataset.json)"
                )
            objects.setdefault(name, (spec, ds.root))
    with dataset_writer(out, overwrite) as root:
        dest = Dataset.create(
            root,
            name=Path(out).name,
            description="merged: " + ", ".join(ds.name for ds in loaded),
            created_by={
                "merge": [{"source": str(ds.root), "created_by": ds.created_by} for ds in loaded]
            },
        )
        for ds in loaded:
            _copy_object_files(ds.root / "objects", dest.root / "objects")
            for entry in ds.clips:
                _copy_clip(ds, entry, dest)
        dest.objects = {name: spec for name, (spec, _) in objects.items()}
        dest.save()
    return Dataset.load(out)


def _copy_clip(source: Dataset, entry: ClipEntry, dest: Dataset) -> None:
    """``entry``'s clip file copied byte for byte from ``source`` and listed in ``dest``."""
    target = dest.root / entry.file
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(source.root / entry.file, target)
    dest.clips.append(entry)


def _copy_object_files(src: Path, dst: Path) -> None:
    """``src``'s object files into ``dst``; a file already there must be the same bytes."""
    if not src.is_dir():
        return
    for path in sorted(p for p in src.rglob("*") if p.is_file()):
        target = dst / path.relative_to(src)
        if target.exists():
            if not filecmp.cmp(path, target, shallow=False):
                raise ValueError(
                    f"{path} and the merged {target.relative_to(dst.parent)} differ: two "
                    "datasets ship different files under the same object name"
                )
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, target)


def select_clips(
    source: str | Path,
    names: Sequence[str],
    out: str | Path,
    overwrite: bool = False,
    why: dict | None = None,
) -> Dataset:
    """Write the clips ``names`` of ``source`` (in its order) into a new dataset ``out`` with
    the objects they use; ``why`` (how they were chosen) goes into ``created_by``."""
    ds = Dataset.load(source)
    unknown = sorted(set(names) - set(ds.names()))
    if unknown:
        raise KeyError(f"'{unknown[0]}' is not a clip of {ds.root}; it has {', '.join(ds.names())}")
    if not names:
        raise ValueError(f"no clips of {ds.root} chosen: nothing to write to {out}")
    kept = [e for e in ds.clips if e.name in set(names)]
    with dataset_writer(out, overwrite) as root:
        dest = Dataset.create(
            root,
            name=Path(out).name,
            description=f"{len(kept)} of the {len(ds)} clips of {ds.name}",
            created_by={
                "select": {"source": str(ds.root), "created_by": ds.created_by, **(why or {})}
            },
        )
        _copy_object_files(ds.root / "objects", dest.root / "objects")
        for entry in kept:
            _copy_clip(ds, entry, dest)
        dest.objects = {e.object: ds.objects[e.object] for e in kept}
        dest.save()
    return Dataset.load(out)
