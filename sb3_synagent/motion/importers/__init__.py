"""Importers: real motion data into native datasets, one module per source.

Each ``import_<source>`` writes a dataset folder (clips + manifest + the objects they use) and
returns an :class:`ImportReport` listing what was imported and every bad input with its reason.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sb3_synagent.common.provenance import provenance
from sb3_synagent.motion.clip import Clip
from sb3_synagent.motion.dataset import Dataset, dataset_writer
from sb3_synagent.motion.importers.base import ImportReport, PickleNotAllowedError, import_many
from sb3_synagent.motion.importers.core4d import read_core4d_sequence
from sb3_synagent.motion.importers.intermimic import read_intermimic
from sb3_synagent.motion.importers.omomo_raw import read_omomo_raw
from sb3_synagent.motion.units import UNITS, check_plausible, scale_clip
from sb3_synagent.objects.catalogue import CATALOGUE

__all__ = [
    "ImportReport",
    "NothingImported",
    "PickleNotAllowedError",
    "import_core4d",
    "import_intermimic",
    "import_omomo_raw",
    "read_core4d_sequence",
    "read_intermimic",
    "read_omomo_raw",
]

_MESH_SUFFIXES = (".obj", ".stl", ".ply")


def _find_mesh(objects_dir: Path, name: str) -> Path | None:
    for cand in (
        objects_dir / name / f"{name}.obj",
        objects_dir / f"{name}.obj",
        objects_dir / f"{name}_cleaned_simplified.obj",
        objects_dir / f"{name}_m.obj",
    ):
        if cand.exists():
            return cand
    return None


def _copy_object(
    ds: Dataset, objects_dir: Path | None, name: str, scale: float = 1.0, catalogue: bool = False
) -> bool:
    """Put object ``name`` in the dataset's table (copying its mesh/points from
    ``objects_dir``, or, only with ``catalogue``, the procedural catalogue object of that
    name); False if it is found in neither."""
    if name in ds.objects:
        return True
    if objects_dir is not None:
        mesh = _find_mesh(objects_dir, name)
        points = objects_dir / name / "sample_points.npy"
        dest = ds.root / "objects" / name
        spec: dict = {}
        if points.exists():
            dest.mkdir(parents=True, exist_ok=True)
            pts = np.load(points, allow_pickle=False) * scale
            np.save(dest / "sample_points.npy", pts)
            spec = {"kind": "points", "points": f"objects/{name}/sample_points.npy"}
        if mesh is not None:
            dest.mkdir(parents=True, exist_ok=True)
            if scale == 1.0:
                shutil.copyfile(mesh, dest / f"{name}.obj")
            else:
                import trimesh

                m = trimesh.load(mesh, force="mesh", process=False)
                m.apply_scale(scale)
                m.export(dest / f"{name}.obj")
            spec.update({"kind": "mesh", "path": f"objects/{name}/{name}.obj"})
        if spec:
            if scale != 1.0:
                spec["scale_applied"] = scale
            ds.add_object(name, spec)
            return True
    if catalogue and name in CATALOGUE:
        ds.add_object(name, {"kind": "catalogue", "name": name})
        return True
    return False


def _objects_folder(objects_dir: str | Path | None, catalogue: bool) -> Path | None:
    """The ``--objects`` folder, checked: it must exist; without one (and without
    ``catalogue``) real clips would have no object to bind to."""
    if objects_dir is None:
        if not catalogue:
            raise ValueError(
                "no --objects folder: real clips need their own object meshes "
                "(give --objects FOLDER), or pass --catalogue-objects to bind "
                "each object name to the procedural catalogue object of that "
                "name (a different shape than the real one)"
            )
        return None
    folder = Path(objects_dir)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: --objects folder not found")
    return folder


def _object_names(objects_dir: Path | None, catalogue: bool = False) -> set[str]:
    names = set(CATALOGUE) if catalogue else set()
    if objects_dir is not None and objects_dir.is_dir():
        for p in objects_dir.iterdir():
            if p.is_dir() and (
                any((p / f"{p.name}{s}").exists() for s in _MESH_SUFFIXES)
                or (p / "sample_points.npy").exists()
            ):
                names.add(p.name)
            elif p.suffix in _MESH_SUFFIXES:
                names.add(p.stem.removesuffix("_cleaned_simplified").removesuffix("_m"))
    return names


def _finish(
    ds: Dataset, report: ImportReport, objects_dir: Path | None, catalogue: bool = False
) -> ImportReport:
    kept = []
    for clip in report.clips:
        if _copy_object(ds, objects_dir, clip.object_name, catalogue=catalogue):
            ds.add_clip(clip)
            kept.append(clip)
            report.objects[clip.name] = _object_source(ds.objects[clip.object_name])
        else:
            report.failures.append(
                (clip.name, f"field 'object': unknown object '{clip.object_name}'")
            )
    report.clips = kept
    if not kept:
        raise NothingImported(report)
    ds.save()
    return report


def _object_source(spec: dict) -> str:
    if spec.get("kind") == "catalogue":
        return f"catalogue:{spec['name']}"
    return spec.get("path") or spec.get("points", "?")


class NothingImported(ValueError):
    """Nothing was imported: every file was bad (the report lists why); nothing is written."""

    def __init__(self, report: ImportReport):
        super().__init__("nothing imported, nothing written:\n" + report.summary())
        self.report = report


def _sources(src: Path, pattern: str) -> list[Path]:
    if src.is_file():
        return [src]
    if not src.is_dir():
        raise FileNotFoundError(f"{src}: no such file or folder")
    return sorted(src.glob(pattern))


def _new_dataset(root: Path, out: str | Path, importer: str, src: Path, **made: Any) -> Dataset:
    """The dataset being built in ``root`` for ``out``, with how it was made."""
    return Dataset.create(
        root,
        name=Path(out).name,
        created_by=provenance(importer=importer, source=str(src.resolve()), **made),
    )


def _checked(read: Callable[[Any], list[Clip]], unit: str) -> Callable[[Any], list[Clip]]:
    """``read`` whose clips are scaled from ``unit`` to metres and checked for plausibility."""
    if unit not in UNITS:
        raise ValueError(f"unit '{unit}' is not one of {', '.join(UNITS)}")

    def wrapped(src: Any) -> list[Clip]:
        clips = [scale_clip(c, UNITS[unit]) for c in read(src)]
        for clip in clips:
            check_plausible(clip, src)
        return clips

    return wrapped


def import_intermimic(
    src: str | Path,
    out: str | Path,
    objects_dir: str | Path | None = None,
    fps: float = 30.0,
    strict: bool = False,
    progress: bool = False,
    catalogue: bool = False,
    overwrite: bool = False,
    unit: str = "m",
) -> ImportReport:
    """InterMimic ``.pt`` clips (a file or a folder) into a new dataset at ``out``.

    :param objects_dir: the objects' meshes (required unless ``catalogue``)
    :param catalogue: bind object names not found there to the procedural catalogue
    :param unit: the clips' length unit (``m``, ``cm``, ``mm``)
    """
    src = Path(src)
    objects = _objects_folder(objects_dir, catalogue)
    known = _object_names(objects, catalogue)
    files = _sources(src, "*.pt")
    read = _checked(lambda p: [read_intermimic(p, known, fps)], unit)
    with dataset_writer(out, overwrite) as root:
        ds = _new_dataset(
            root,
            out,
            "intermimic",
            src,
            fps=fps,
            strict=strict,
            unit=unit,
            catalogue_objects=catalogue,
        )
        report = _finish(ds, import_many(files, read, strict, progress), objects, catalogue)
    return report


def import_omomo_raw(
    src: str | Path,
    out: str | Path,
    objects_dir: str | Path | None = None,
    allow_pickle: bool = False,
    strict: bool = False,
    progress: bool = False,
    catalogue: bool = False,
    overwrite: bool = False,
    unit: str = "m",
) -> ImportReport:
    """OMOMO joblib file(s) into a new dataset; object meshes are stored scaled."""
    src = Path(src)
    objects = _objects_folder(objects_dir, catalogue)
    known = _object_names(objects, catalogue)
    files = _sources(src, "*.p")
    with dataset_writer(out, overwrite) as root:
        ds = _new_dataset(
            root, out, "omomo_raw", src, strict=strict, unit=unit, catalogue_objects=catalogue
        )

        def points(name: str, scale: float) -> np.ndarray:
            _copy_object(ds, objects, name, scale, catalogue)
            return ds.object_asset(name).surface_points

        inner = ImportReport()

        def read(path: Path) -> list:
            sub, _ = read_omomo_raw(path, allow_pickle, known, points, strict)
            inner.failures.extend(sub.failures)
            return sub.clips

        outer = import_many(files, _checked(read, unit), strict, progress)
        outer.failures = inner.failures + outer.failures
        report = _finish(ds, outer, objects, catalogue)
    return report


def import_core4d(
    src: str | Path,
    out: str | Path,
    fps: float,
    up_axis: str,
    object_name: str,
    objects_dir: str | Path | None = None,
    allow_pickle: bool = False,
    strict: bool = False,
    progress: bool = False,
    catalogue: bool = False,
    overwrite: bool = False,
    unit: str = "m",
) -> ImportReport:
    """CORE4D sequence folder(s) (a folder of them, or one) into a new dataset."""
    src = Path(src)
    objects = _objects_folder(objects_dir, catalogue)
    if not src.is_dir():
        raise FileNotFoundError(f"{src}: no such folder of CORE4D sequences")
    folders = (
        [src]
        if (src / "person1_poses.npz").exists()
        else sorted(p for p in src.iterdir() if p.is_dir())
    )
    with dataset_writer(out, overwrite) as root:
        ds = _new_dataset(
            root,
            out,
            "core4d",
            src,
            fps=fps,
            up_axis=up_axis,
            object=object_name,
            strict=strict,
            unit=unit,
            catalogue_objects=catalogue,
        )
        if not _copy_object(ds, objects, object_name, catalogue=catalogue):
            raise KeyError(
                f"unknown object '{object_name}': not found in {objects} (give "
                "--objects with its mesh, or --catalogue-objects for a catalogue "
                "name)"
            )
        pts = ds.object_asset(object_name).surface_points
        read = _checked(
            lambda f: [read_core4d_sequence(f, fps, up_axis, object_name, pts, allow_pickle)], unit
        )
        report = _finish(ds, import_many(folders, read, strict, progress), objects, catalogue)
    return report
