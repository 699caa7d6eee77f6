"""``synagent data synth | excerpt | merge | filter | import | info | check``."""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

from sb3_synagent.cli.options import (
    add_env_kwargs,
    nonnegative_int,
    positive_float,
    positive_int,
)
from sb3_synagent.common.io import atomic_write_json

OVERWRITE = (
    "replace a dataset of ours already in --out (only its manifest, clips/ and "
    "objects/; any other folder is never written into)"
)


def register(sub) -> None:
    p = sub.add_parser("data", help="make, import and inspect motion datasets")
    dsub = p.add_subparsers(dest="data_command", required=True)

    s = dsub.add_parser("synth", help="generate the synthetic carry dataset")
    s.add_argument("--out", required=True, type=Path, help="new dataset folder")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument(
        "--subjects",
        nargs="+",
        default=None,
        help="subject shapes (default: the five built-in subjects); 'agent' = the "
        "simulated agent's own shape",
    )
    s.add_argument(
        "--agent-shape",
        type=float,
        nargs=10,
        default=None,
        metavar="B",
        help="shape vector of the 'agent' subject (default: the template)",
    )
    s.add_argument("--solo-per-subject", type=nonnegative_int, default=3)
    s.add_argument(
        "--objects",
        nargs="+",
        default=None,
        help="objects of the solo clips (default: every solo carry object)",
    )
    s.add_argument("--pairs", type=nonnegative_int, default=4)
    s.add_argument(
        "--pair-objects",
        nargs="+",
        default=None,
        help="objects of the two-person clips, tried in turn (default: every pair object)",
    )
    s.add_argument(
        "--branches",
        nargs="+",
        type=float,
        default=None,
        metavar="DEG",
        help="one two-person clip per carry turn (degrees, + left), identical up to the carry",
    )
    s.add_argument(
        "--branch-speeds",
        nargs="+",
        type=positive_float,
        default=None,
        metavar="M_PER_S",
        help="likewise one two-person clip per carry speed (with --branches: per turn and speed)",
    )
    s.add_argument(
        "--routes",
        nargs="+",
        type=route_spec,
        default=None,
        metavar="IN,TURN,RADIUS,OUT[,HOLD[,ACCEL]]",
        help="one two-person clip per carry route (instead of --branches): IN m straight, a "
        "TURN-degree turn (+ left) on a RADIUS m circle, OUT m straight, then the object held "
        "HOLD s before it is put down; ACCEL m/s^2: walked from rest at that rate to the "
        "speed, slowing at it to the stop (default: one minimum-jerk sweep); e.g. "
        "1.5,90,1.0,1.0,1.0 or 1,45,1,1,1,0.27",
    )
    s.add_argument(
        "--solo-backward",
        action="store_true",
        help="carry the solo clips walking backwards (as a pair's front carrier walks)",
    )
    s.add_argument("--fps", type=positive_float, default=30.0)
    s.add_argument("--overwrite", action="store_true", help=OVERWRITE)
    s.set_defaults(func=cmd_synth)

    e = dsub.add_parser("excerpt", help="cut every clip to a few seconds around its lift")
    e.add_argument("dataset", type=Path)
    e.add_argument("--out", required=True, type=Path, help="new dataset folder")
    e.add_argument("--seconds", type=positive_float, default=4.0, help="length of each excerpt")
    e.add_argument(
        "--lead", type=float, default=1.0, help="seconds kept before the object leaves the ground"
    )
    e.add_argument(
        "--rise",
        type=float,
        default=0.02,
        help="metres above its first height at which the object counts as lifted",
    )
    e.add_argument(
        "--before-set-down",
        action="store_true",
        help="end each excerpt sooner where its object starts back to the ground (5 cm below "
        "its carried height on its first way down), for tasks that carry and hold only",
    )
    e.add_argument("--subsets", nargs="+", default=None, help="only these subsets")
    e.add_argument(
        "--max-agents",
        type=positive_int,
        default=None,
        help="only clips of at most this many people",
    )
    e.add_argument("--overwrite", action="store_true", help=OVERWRITE)
    e.set_defaults(func=cmd_excerpt)

    m = dsub.add_parser("merge", help="several datasets as one (clips copied as they are)")
    m.add_argument("datasets", nargs="+", type=Path, help="two or more dataset folders")
    m.add_argument("--out", required=True, type=Path, help="new dataset folder")
    m.add_argument("--overwrite", action="store_true", help=OVERWRITE)
    m.set_defaults(func=cmd_merge)

    flt = dsub.add_parser(
        "filter",
        help="keep the clips open-loop PD tracking holds for a while but does not complete",
    )
    flt.add_argument("dataset", type=Path)
    flt.add_argument("--out", required=True, type=Path, help="new dataset folder")
    flt.add_argument(
        "--pd-min-steps",
        required=True,
        type=positive_int,
        help="keep a clip when PD tracking from frame 0 lasts at least this many steps",
    )
    flt.add_argument(
        "--keep-complete",
        action="store_true",
        help="also keep clips PD tracking completes (default: dropped, nothing to learn)",
    )
    add_env_kwargs(
        flt, "the scene's options, as the training config's env_kwargs (e.g. hands:none)"
    )
    flt.add_argument("--overwrite", action="store_true", help=OVERWRITE)
    flt.set_defaults(func=cmd_filter)

    i = dsub.add_parser("import", help="import real motion data into a native dataset")
    i.add_argument("source", choices=("intermimic", "omomo", "core4d"))
    i.add_argument("src", type=Path, help="file or folder to import")
    i.add_argument("--out", required=True, type=Path, help="new dataset folder")
    i.add_argument(
        "--objects",
        type=Path,
        default=None,
        help="folder with the objects' meshes (<name>/<name>.obj, sample_points.npy)",
    )
    i.add_argument("--strict", action="store_true", help="stop at the first bad file")
    i.add_argument(
        "--allow-pickle",
        action="store_true",
        help="allow unpickling (OMOMO raw, CORE4D): only for files you trust, "
        "unpickling runs code from the file",
    )
    i.add_argument(
        "--fps",
        type=positive_float,
        default=None,
        help="frame rate (InterMimic/OMOMO default 30; required for CORE4D)",
    )
    i.add_argument(
        "--up-axis", choices=("y", "z"), default=None, help="source up axis (required for CORE4D)"
    )
    i.add_argument("--object", default=None, help="object name (CORE4D)")
    i.add_argument(
        "--catalogue-objects",
        action="store_true",
        help="bind object names not found in --objects to the procedural catalogue "
        "object of the same name (a different shape than the real object)",
    )
    i.add_argument(
        "--unit",
        choices=("m", "cm", "mm"),
        default="m",
        help="the source's length unit (default metres)",
    )
    i.add_argument("--overwrite", action="store_true", help=OVERWRITE)
    i.set_defaults(func=cmd_import)

    f = dsub.add_parser("info", help="summarise a dataset")
    f.add_argument("dataset", type=Path)
    f.add_argument("--json", action="store_true", help="print JSON instead of a table")
    f.set_defaults(func=cmd_info)

    c = dsub.add_parser("check", help="kinematic quality figures per clip")
    c.add_argument("dataset", type=Path)
    c.add_argument("--json", action="store_true", help="print JSON instead of a table")
    c.add_argument("--out", type=Path, default=None, help="also write the JSON report here")
    c.set_defaults(func=cmd_check)


def route_spec(text: str):
    """A carry route ``IN,TURN,RADIUS,OUT[,HOLD[,ACCEL]]``, read when parsed."""
    from sb3_synagent.motion.synthetic.scenes import Route

    try:
        return Route.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def cmd_synth(args: argparse.Namespace) -> int:
    from sb3_synagent.motion.synthetic import synthesize

    ds = synthesize(
        args.out,
        seed=args.seed,
        subjects=args.subjects,
        solo_per_subject=args.solo_per_subject,
        pairs=args.pairs,
        agent_shape=args.agent_shape,
        fps=args.fps,
        progress=True,
        solo_objects=args.objects,
        overwrite=args.overwrite,
        pair_objects=args.pair_objects,
        branches=args.branches,
        branch_speeds=args.branch_speeds,
        solo_backward=args.solo_backward,
        routes=args.routes,
    )
    print(f"wrote {len(ds)} clips to {args.out}")
    return 0


def cmd_excerpt(args: argparse.Namespace) -> int:
    from sb3_synagent.motion.excerpt import excerpt_dataset

    ds, skipped = excerpt_dataset(
        args.dataset,
        args.out,
        args.seconds,
        args.lead,
        args.rise,
        args.subsets,
        args.max_agents,
        args.overwrite,
        args.before_set_down,
    )
    for line in skipped:
        print(f"skipped {line}", file=sys.stderr)
    cut = " (or to the set-down)" if args.before_set_down else ""
    print(f"wrote {len(ds)} excerpts of {args.seconds:g} s{cut} to {args.out}")
    return 0


def cmd_merge(args: argparse.Namespace) -> int:
    from sb3_synagent.motion.merge import merge_datasets

    ds = merge_datasets(args.datasets, args.out, args.overwrite)
    print(f"wrote {len(ds)} clips of {len(args.datasets)} datasets to {args.out}")
    return 0


def cmd_filter(args: argparse.Namespace) -> int:
    from sb3_synagent.cli.options import parse_env_kwargs
    from sb3_synagent.eval.pd_filter import PDRule, filter_record, pd_episodes
    from sb3_synagent.motion.dataset import check_output
    from sb3_synagent.motion.merge import select_clips

    check_output(args.out, args.overwrite)  # before minutes of physics
    rule = PDRule(args.pd_min_steps, incomplete=not args.keep_complete)
    env_kwargs = parse_env_kwargs(args.env_kwargs)
    results = pd_episodes(args.dataset, env_kwargs, progress=True)
    kept = [r.clip for r in results if rule.keeps(r)]
    for r in results:
        verdict = "keep" if rule.keeps(r) else "drop"
        print(f"{verdict}  {r.clip}  PD {r.length} steps, {r.termination}")
    if not kept:
        print(f"no clip of {args.dataset} passes: nothing written", file=sys.stderr)
        return 1
    why = {"pd_filter": filter_record(rule, env_kwargs, results)}
    select_clips(args.dataset, kept, args.out, args.overwrite, why)
    print(f"wrote {len(kept)} of {len(results)} clips to {args.out}")
    return 0


def cmd_import(args: argparse.Namespace) -> int:
    from sb3_synagent.motion import importers

    common = dict(
        strict=args.strict,
        progress=True,
        catalogue=args.catalogue_objects,
        overwrite=args.overwrite,
        unit=args.unit,
    )
    if args.source == "intermimic":
        report = importers.import_intermimic(
            args.src, args.out, args.objects, fps=args.fps or 30.0, **common
        )
    elif args.source == "omomo":
        report = importers.import_omomo_raw(
            args.src, args.out, args.objects, allow_pickle=args.allow_pickle, **common
        )
    else:
        missing = [
            n
            for n, v in (
                ("--fps", args.fps),
                ("--up-axis", args.up_axis),
                ("--object", args.object),
            )
            if v is None
        ]
        if missing:
            raise ValueError(
                f"CORE4D import needs {', '.join(missing)}: CORE4D documents "
                "neither its frame rate nor its up axis, and we never guess them"
            )
        report = importers.import_core4d(
            args.src,
            args.out,
            args.fps,
            args.up_axis,
            args.object,
            args.objects,
            allow_pickle=args.allow_pickle,
            **common,
        )
    print(report.summary())
    return 0


def dataset_info(root: Path) -> dict:
    from sb3_synagent.motion import Dataset

    ds = Dataset.load(root)
    per: dict[str, dict] = defaultdict(
        lambda: {"clips": 0, "frames": 0, "seconds": 0.0, "agents": set(), "objects": set()}
    )
    for e in ds.clips:
        row = per[e.subset]
        row["clips"] += 1
        row["frames"] += e.n_frames
        row["seconds"] += e.n_frames / e.fps
        row["agents"].add(e.n_agents)
        row["objects"].add(e.object)
    subsets = {
        k: {**v, "agents": sorted(v["agents"]), "objects": sorted(v["objects"])}
        for k, v in sorted(per.items())
    }
    return {
        "dataset": str(root),
        "name": ds.name,
        "clips": len(ds),
        "frames": sum(e.n_frames for e in ds.clips),
        "seconds": round(sum(e.n_frames / e.fps for e in ds.clips), 2),
        "objects": sorted(ds.objects),
        "subsets": subsets,
    }


def cmd_info(args: argparse.Namespace) -> int:
    info = dataset_info(args.dataset)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(
        f"{info['name']}: {info['clips']} clips, {info['frames']} frames "
        f"({info['seconds']:.1f} s), {len(info['objects'])} objects"
    )
    print(f"{'subset':<20} {'clips':>5} {'frames':>7} {'seconds':>8}  agents  objects")
    for name, row in info["subsets"].items():
        print(
            f"{name:<20} {row['clips']:>5} {row['frames']:>7} {row['seconds']:>8.1f}  "
            f"{','.join(map(str, row['agents'])):<6}  {', '.join(row['objects'])}"
        )
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from sb3_synagent.motion import Dataset
    from sb3_synagent.motion.quality import clip_quality, format_table, summarize

    ds = Dataset.load(args.dataset)
    if not len(ds):
        print(f"{args.dataset}: the dataset lists no clips; nothing to check")
        return 1
    rows = []
    for clip in tqdm(
        ds.iter_clips(),
        total=len(ds),
        desc="check",
        unit="clip",
        file=sys.stderr,
        disable=args.json,
    ):
        rows.append(clip_quality(clip, ds.object_asset(clip.object_name).surface_points))
    report: dict[str, Any] = {
        "dataset": str(args.dataset),
        "summary": summarize(rows),
        "clips": [r.as_dict() for r in rows],
    }
    if args.out:
        atomic_write_json(args.out, report)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_table(rows, report["summary"]))
    return 0
