"""Retarget a whole dataset, clip by clip (in worker processes), with the quality report.

Each clip is retargeted, optionally smoothed, and scored next to direct transfer. A clip with
bad frames (solver not finite, or ending worse than it started) is reported and not written;
``strict`` makes it fatal. The new dataset holds the good clips and their objects.
"""

from __future__ import annotations

import multiprocessing
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.common.io import atomic_write_json, atomic_write_text
from sb3_synagent.common.provenance import provenance
from sb3_synagent.motion.clip import Clip
from sb3_synagent.motion.dataset import Dataset, dataset_writer
from sb3_synagent.retarget import report as rp
from sb3_synagent.retarget.direct import direct_clip
from sb3_synagent.retarget.palms import Solid, convex_solids
from sb3_synagent.retarget.pipeline import (
    RetargetConfig,
    RetargetResult,
    mesh_vertices,
    retarget_clip,
)
from sb3_synagent.retarget.smoothing import SmoothConfig


@dataclass
class BatchReport:
    written: list[str] = field(default_factory=list)
    failures: list[tuple[str, str]] = field(default_factory=list)
    rows: list[rp.RetargetQuality] = field(default_factory=list)

    def summary(self) -> dict:
        return rp.summarize(self.rows)


def score_motion(
    clip: Clip,
    candidate: Clip,
    asset,
    result: RetargetResult,
    config: RetargetConfig,
    planes,
    method: str,
    fps: float | None = None,
    solids: list[Solid] | None = None,
) -> rp.RetargetQuality:
    """The quality row of ``candidate`` (a motion of ``clip`` on our humanoid), scored with the
    Interact Mesh ``result`` was solved on (``planes`` / ``solids``: the object's, made once)."""
    joints = np.stack([a.body_pos for a in candidate.agents], 1)
    verts, _ = mesh_vertices(
        joints,
        clip,
        asset.surface_points,
        config,
        result.problem.names,
        anchors_from=result.source_joints,
    )
    return rp.evaluate(
        candidate,
        clip,
        asset,
        result.problem.mesh,
        result.problem.source,
        verts,
        method,
        fps,
        planes,
        solids,
    )


def retarget_one(
    src_root: str, name: str, shape, config: RetargetConfig, smooth: SmoothConfig | None
):
    """Worker job: ``(clip or None, quality rows, failure reason or None)``."""
    import torch

    torch.set_num_threads(1)
    ds = Dataset.load(src_root)
    try:
        clip = ds.clip(name)
        asset = ds.object_asset(clip.object_name)
        shapes = [shape] * clip.n_agents
        planes, solids = rp.part_planes(asset), convex_solids(asset)
        result = retarget_clip(
            clip,
            asset.surface_points,
            shapes,
            config,
            smooth=smooth,
            object_planes=planes,
            object_solids=solids,
        )
        out = result.clip
        skels = [Skeleton.from_shape(shape, config.hands) for _ in clip.agents]
        direct = direct_clip(clip, skels)
        rows = [
            score_motion(clip, direct, asset, result, config, planes, "direct", None, solids),
            score_motion(
                clip, out, asset, result, config, planes, "retargeted", result.fps, solids
            ),
        ]
    except (ValueError, KeyError) as exc:
        return None, [], f"{exc}"
    if result.bad_frames:
        frames = result.bad_frames
        return (
            None,
            rows,
            (f"solver failed on {len(frames)} frame(s) (first {frames[:5]}): not written"),
        )
    return out, rows, None


def _copy_objects(src: Dataset, dst: Dataset, names: set[str]) -> None:
    for name in sorted(names):
        spec = src.objects[name]
        folder = src.root / "objects" / name
        if folder.is_dir():
            shutil.copytree(folder, dst.root / "objects" / name, dirs_exist_ok=True)
        dst.add_object(name, dict(spec))


#: files a retargeted dataset owns besides the dataset's own (``--overwrite`` replaces them)
REPORT_FILES = ("retarget_report.json", "retarget_report.txt", "retarget_compare.png")


def retarget_dataset(
    src: str | Path,
    out: str | Path,
    shape=None,
    config: RetargetConfig | None = None,
    smooth: SmoothConfig | None = None,
    workers: int = 1,
    pair: bool = False,
    strict: bool = False,
    clips: list[str] | None = None,
    progress: bool = True,
    overwrite: bool = False,
) -> BatchReport:
    """Retarget the clips of dataset ``src`` onto our humanoid with ``shape`` into ``out``
    (built aside and moved into place at the end; nothing is written when no clip succeeds,
    or when ``strict`` stops at a failure).

    The people of a clip are always solved together; ``pair`` keeps only the clips with two
    or more people (the two-person subsets)."""
    config = config or RetargetConfig()
    source = Dataset.load(src)
    names = clips or source.names()
    unknown = sorted(set(names) - set(source.names()))
    if unknown:
        raise KeyError(f"{src}: no clip named '{unknown[0]}'")
    if pair:
        names = [e.name for e in source.clips if e.name in names and e.n_agents >= 2]
    with dataset_writer(out, overwrite, REPORT_FILES) as root:
        dst = Dataset.create(
            root,
            name=Path(out).name,
            created_by=provenance(
                retarget={
                    "source": str(Path(src).resolve()),
                    "shape": None if shape is None else list(map(float, shape)),
                    "hands": config.hands,
                    "mesh": config.mesh_form,
                    "pair": pair,
                    "smooth": None if smooth is None else smooth.__dict__,
                }
            ),
        )
        report = _retarget_all(source, dst, names, shape, config, smooth, workers, strict, progress)
        if not report.written:
            raise ValueError(
                f"{src}: no clip could be retargeted ({len(report.failures)} "
                "failed); nothing was written"
            )
        dst.save()
        atomic_write_json(
            root / "retarget_report.json",
            {
                "summary": report.summary(),
                "failures": report.failures,
                "clips": [r.as_dict() for r in report.rows],
            },
        )
        atomic_write_text(root / "retarget_report.txt", rp.format_summary(report.summary()))
    return report


def _retarget_all(
    source: Dataset,
    dst: Dataset,
    names: list[str],
    shape,
    config,
    smooth,
    workers: int,
    strict: bool,
    progress: bool,
) -> BatchReport:
    from tqdm import tqdm

    report = BatchReport()
    jobs = [(str(source.root), n, shape, config, smooth) for n in names]
    bar = tqdm(total=len(jobs), desc="retarget", unit="clip", file=sys.stderr, disable=not progress)
    pool = None
    if workers > 1:
        pool = multiprocessing.get_context("spawn").Pool(workers)
        results = pool.imap(_star, jobs)
    else:
        results = map(_star, jobs)  # type: ignore[assignment]
    try:
        for name, (clip, rows, failure) in zip(names, results):
            report.rows += rows
            if failure:
                report.failures.append((name, failure))
                bar.write(f"{name}: {failure}")
                if strict:
                    raise ValueError(f"{name}: {failure} (--strict: nothing was written)")
            else:
                if clip.object_name not in dst.objects:
                    _copy_objects(source, dst, {clip.object_name})
                dst.add_clip(clip)
                report.written.append(name)
            bar.update(1)
    finally:
        bar.close()
        if pool is not None:
            pool.terminate()
    return report


def _star(job):
    return retarget_one(*job)
