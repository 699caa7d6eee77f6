"""A dataset folder: ``dataset.json`` (the manifest) + ``clips/*.npz`` + ``objects/``.

The manifest lists every clip with its file, subset, frame and agent counts, and the table of
objects the clips name (catalogue names, or meshes/points inside the folder). Writes are atomic:
each clip file is replaced whole, and the manifest is rewritten last.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sb3_synagent.common.io import atomic_write_json, temporary_dir
from sb3_synagent.common.schema import (
    ConfigValueError,
    PositiveFloat,
    PositiveInt,
    build_dataclass,
)
from sb3_synagent.motion.clip import Clip, MotionFormatError
from sb3_synagent.objects.asset import ObjectAsset
from sb3_synagent.objects.registry import resolve_object

MANIFEST = "dataset.json"
MANIFEST_FORMAT = "sb3_synagent.dataset"
MANIFEST_VERSION = 1
_MANIFEST_KEYS = {"format", "version", "name", "description", "clips", "objects", "created_by"}
_CLIP_KEYS = {"name", "file", "subset", "n_frames", "n_agents", "fps", "object"}


@dataclass
class ClipEntry:
    """One manifest row."""

    name: str
    file: str
    subset: str
    n_frames: PositiveInt
    n_agents: PositiveInt
    fps: PositiveFloat
    object: str

    def to_json(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class Dataset:
    """A folder of clips and the objects they use.

    :param root: the folder
    :param objects: object name -> manifest spec (see :func:`resolve_object`)
    """

    root: Path
    name: str
    clips: list[ClipEntry] = field(default_factory=list)
    objects: dict[str, dict[str, Any]] = field(default_factory=dict)
    description: str = ""
    created_by: dict[str, Any] = field(default_factory=dict)
    _assets: dict[str, ObjectAsset] = field(default_factory=dict, repr=False)

    @classmethod
    def create(
        cls,
        root: str | Path,
        name: str | None = None,
        description: str = "",
        created_by: dict[str, Any] | None = None,
    ) -> Dataset:
        """A new empty dataset in ``root`` (created if needed; refuses a non-empty manifest)."""
        root = Path(root)
        if (root / MANIFEST).exists():
            raise FileExistsError(f"{root / MANIFEST} exists; choose an empty folder")
        (root / "clips").mkdir(parents=True, exist_ok=True)
        return cls(root, name or root.name, description=description, created_by=created_by or {})

    @classmethod
    def load(cls, root: str | Path) -> Dataset:
        """Read a dataset folder's manifest (clips are read lazily)."""
        root = Path(root)
        path = root / MANIFEST
        if not path.exists():
            raise FileNotFoundError(
                f"{path}: no dataset manifest here (make one with "
                "'synagent data synth' or 'synagent data import')"
            )
        try:
            raw = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise MotionFormatError(path, "<file>", f"not JSON ({exc})") from exc
        unknown = set(raw) - _MANIFEST_KEYS
        if unknown:
            raise MotionFormatError(path, sorted(unknown)[0], "unknown key")
        if raw.get("format") != MANIFEST_FORMAT:
            raise MotionFormatError(path, "format", f"expected '{MANIFEST_FORMAT}'")
        if raw.get("version") != MANIFEST_VERSION:
            raise MotionFormatError(path, "version", f"expected {MANIFEST_VERSION}")
        entries = []
        for i, row in enumerate(raw.get("clips", [])):
            extra = set(row) - _CLIP_KEYS
            missing = _CLIP_KEYS - set(row)
            if extra or missing:
                key = sorted(extra or missing)[0]
                raise MotionFormatError(
                    path, f"clips[{i}].{key}", "unknown key" if extra else "missing"
                )
            try:
                entries.append(build_dataclass(ClipEntry, row, str(path), f"clips[{i}]."))
            except ConfigValueError as exc:
                raise MotionFormatError(path, f"clips[{i}]", str(exc).split(": ", 1)[1]) from None
        return cls(
            root,
            raw.get("name", root.name),
            entries,
            dict(raw.get("objects", {})),
            raw.get("description", ""),
            raw.get("created_by", {}),
        )

    # -- writing -------------------------------------------------------------------------
    def add_object(self, name: str, spec: dict[str, Any]) -> None:
        self.objects[name] = spec

    def add_clip(self, clip: Clip) -> ClipEntry:
        """Write ``clip`` into ``clips/`` (replacing one of the same name) and list it."""
        if clip.object_name not in self.objects:
            raise MotionFormatError(
                clip.name,
                "object_name",
                f"'{clip.object_name}' is not in the dataset's object table",
            )
        rel = f"clips/{clip.name}.npz"
        clip.save(self.root / rel)
        entry = ClipEntry(
            clip.name,
            rel,
            clip.subset,
            clip.n_frames,
            clip.n_agents,
            float(clip.fps),
            clip.object_name,
        )
        self.clips = [e for e in self.clips if e.name != clip.name] + [entry]
        return entry

    def save(self) -> None:
        """Rewrite the manifest atomically."""
        atomic_write_json(
            self.root / MANIFEST,
            {
                "format": MANIFEST_FORMAT,
                "version": MANIFEST_VERSION,
                "name": self.name,
                "description": self.description,
                "created_by": self.created_by,
                "objects": self.objects,
                "clips": [e.to_json() for e in self.clips],
            },
        )

    # -- reading -------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.clips)

    def names(self) -> list[str]:
        return [e.name for e in self.clips]

    def subsets(self) -> list[str]:
        return sorted({e.subset for e in self.clips})

    def clip(self, name: str) -> Clip:
        for e in self.clips:
            if e.name == name:
                return Clip.load(self.root / e.file)
        raise KeyError(f"{self.root}: no clip named '{name}'")

    def iter_clips(self, subset: str | None = None) -> Iterator[Clip]:
        for e in self.clips:
            if subset is None or e.subset == subset:
                yield Clip.load(self.root / e.file)

    def object_asset(self, name: str) -> ObjectAsset:
        """The object ``name`` built from the table (cached per dataset instance)."""
        if name not in self._assets:
            if name not in self.objects:
                raise KeyError(f"{self.root / MANIFEST}: object '{name}' is not in 'objects'")
            self._assets[name] = resolve_object(name, self.objects[name], self.root)
        return self._assets[name]


#: What a dataset folder of ours owns: ``--overwrite`` replaces these and nothing else.
OWNED = (MANIFEST, "clips", "objects")


def is_dataset(folder: Path) -> bool:
    """A folder holding a manifest of our format."""
    try:
        return json.loads((folder / MANIFEST).read_text()).get("format") == MANIFEST_FORMAT
    except (OSError, ValueError, AttributeError):
        return False


def check_output(out: str | Path, overwrite: bool = False) -> Path:
    """Refuse an output folder a new dataset may not be written to: a dataset of ours without
    ``overwrite``, or any other non-empty folder (whose files are never touched)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"{out} is a file; give a folder for the dataset")
    if out.is_dir() and any(out.iterdir()):
        if not is_dataset(out):
            raise FileExistsError(
                f"{out} is not empty and holds no dataset of ours; choose a "
                "new or empty folder (nothing in it is touched)"
            )
        if not overwrite:
            raise FileExistsError(
                f"{out} already holds a dataset; pass --overwrite to "
                "replace it (only its manifest, clips/ and objects/ are "
                "replaced) or choose another folder"
            )
    return out


@contextlib.contextmanager
def dataset_writer(
    out: str | Path, overwrite: bool = False, owned: tuple[str, ...] = ()
) -> Iterator[Path]:
    """Build a dataset in a temporary sibling folder (yielded) and move it into ``out`` when
    the block ends without an error; on an error or Ctrl-C the temporary folder is removed and
    ``out`` is left as it was.

    ``out`` is checked first (:func:`check_output`). Replacing a dataset of ours removes only
    :data:`OWNED`, the names in ``owned`` and the names the new one writes; the manifest is
    replaced last, in one rename, so a folder with a manifest always lists complete clips.
    """
    out = check_output(out, overwrite)
    for stale in out.resolve().parent.glob(f".{out.name}.*.tmp"):  # left by a killed write
        shutil.rmtree(stale, ignore_errors=True)
    tmp = temporary_dir(out.resolve().parent, out.name)
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    try:
        if not out.exists() or not any(out.iterdir()):
            if out.exists():
                out.rmdir()
            tmp.rename(out)
            return
        names = [p.name for p in tmp.iterdir()]
        replace = (set(OWNED) | set(owned) | set(names)) - {MANIFEST}
        aside = temporary_dir(out, "replaced")
        for name in sorted(replace):
            if (out / name).exists():
                (out / name).rename(aside / name)
            if (tmp / name).exists():
                (tmp / name).rename(out / name)
        if (tmp / MANIFEST).exists():
            os.replace(tmp / MANIFEST, out / MANIFEST)
        shutil.rmtree(aside)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
