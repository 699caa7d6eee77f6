"""Importers: real motion data into native datasets, one module per source.

Each ``import_<source>`` writes a dataset folder (clips + manifest + the objects they use) and
returns an :class:`ImportReport` listing what was imported and every bad input with its reason.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from sb3_synagent.common.provenance import provenance
from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.motion.importers.base import ImportReport, PickleNotAllowedError, import_many
from sb3_synagent.motion.importers.core4d import read_core4d_sequence
from sb3_synagent.motion.importers.intermimic import read_intermimic
from sb3_synagent.motion.importers.omomo_raw import read_omomo_raw
from sb3_synagent.objects.catalogue import CATALOGUE

__all__ = [
    "ImportReport", "PickleNotAllowedError", "import_core4d", "import_intermimic",
    "import_omomo_raw", "read_core4d_sequence", "read_intermimic", "read_omomo_raw",
]

_MESH_SUFFIXES = (".obj", ".stl", ".ply")


def _find_mesh(objects_dir: Path, name: str) -> Path | None:
    for cand in (objects_dir / name / f"{name}.obj", objects_dir / f"{name}.obj",
                 objects_dir / f"{name}_cleaned_simplified.obj", objects_dir / f"{name}_m.obj"):
        if cand.exists():
            return cand
    return None


def _copy_object(ds: Dataset, objects_dir: Path | None, name: str, scale: float = 1.0) -> bool:
    """Put object ``name`` in the dataset's table (copying its mesh/points); False if unknown."""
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
    if name in CATALOGUE:
        ds.add_object(name, {"kind": "catalogue", "name": name})
        return True
    return False


def _object_names(objects_dir: Path | None) -> set[str]:
    names = set(CATALOGUE)
    if objects_dir is not None and objects_dir.is_dir():
        for p in objects_dir.iterdir():
            if p.is_dir() and (any((p / f"{p.name}{s}").exists() for s in _MESH_SUFFIXES)
                               or (p / "sample_points.npy").exists()):
                names.add(p.name)
            elif p.suffix in _MESH_SUFFIXES:
                names.add(p.stem.removesuffix("_cleaned_simplified").removesuffix("_m"))
    return names


def _finish(ds: Dataset, report: ImportReport, objects_dir: Path | None) -> ImportReport:
    kept = []
    for clip in report.clips:
        if _copy_object(ds, objects_dir, clip.object_name):
            ds.add_clip(clip)
            kept.append(clip)
        else:
            report.failures.append((clip.name, f"field 'object': unknown object "
                                    f"'{clip.object_name}'"))
    report.clips = kept
    ds.save()
    return report


def _sources(src: Path, pattern: str) -> list[Path]:
    if src.is_file():
        return [src]
    if not src.is_dir():
        raise FileNotFoundError(f"{src}: no such file or folder")
    return sorted(src.glob(pattern))


def import_intermimic(src: str | Path, out: str | Path, objects_dir: str | Path | None = None,
                      fps: float = 30.0, strict: bool = False, progress: bool = False
                      ) -> ImportReport:
    """InterMimic ``.pt`` clips (a file or a folder) into a new dataset at ``out``."""
    src = Path(src)
    objects_dir = Path(objects_dir) if objects_dir else None
    known = _object_names(objects_dir)
    ds = Dataset.create(out, created_by=provenance(importer="intermimic", source=str(src),
                                                   fps=fps, strict=strict))
    report = import_many(_sources(src, "*.pt"), lambda p: [read_intermimic(p, known, fps)],
                         strict, progress)
    return _finish(ds, report, objects_dir)


def import_omomo_raw(src: str | Path, out: str | Path, objects_dir: str | Path | None = None,
                     allow_pickle: bool = False, strict: bool = False, progress: bool = False
                     ) -> ImportReport:
    """OMOMO joblib file(s) into a new dataset; object meshes are stored scaled."""
    src = Path(src)
    objects_dir = Path(objects_dir) if objects_dir else None
    known = _object_names(objects_dir)
    ds = Dataset.create(out, created_by=provenance(importer="omomo_raw", source=str(src),
                                                   strict=strict))

    def points(name: str, scale: float) -> np.ndarray:
        _copy_object(ds, objects_dir, name, scale)
        return ds.object_asset(name).surface_points

    report = ImportReport()
    files = _sources(src, "*.p")

    def read(path: Path) -> list:
        sub, _ = read_omomo_raw(path, allow_pickle, known, points, strict)
        report.failures.extend(sub.failures)
        return sub.clips

    outer = import_many(files, read, strict, progress)
    outer.failures = report.failures + outer.failures
    return _finish(ds, outer, objects_dir)


def import_core4d(src: str | Path, out: str | Path, fps: float, up_axis: str,
                  object_name: str, objects_dir: str | Path | None = None,
                  allow_pickle: bool = False, strict: bool = False, progress: bool = False
                  ) -> ImportReport:
    """CORE4D sequence folder(s) (a folder of them, or one) into a new dataset."""
    src = Path(src)
    objects_dir = Path(objects_dir) if objects_dir else None
    ds = Dataset.create(out, created_by=provenance(importer="core4d", source=str(src), fps=fps,
                                                   up_axis=up_axis, object=object_name,
                                                   strict=strict))
    if not _copy_object(ds, objects_dir, object_name):
        raise KeyError(f"unknown object '{object_name}': give --objects with its mesh or "
                       "use a catalogue name")
    pts = ds.object_asset(object_name).surface_points
    folders = [src] if (src / "person1_poses.npz").exists() else sorted(
        p for p in src.iterdir() if p.is_dir())
    report = import_many(folders, lambda f: [read_core4d_sequence(
        f, fps, up_axis, object_name, pts, allow_pickle)], strict, progress)
    return _finish(ds, report, objects_dir)
