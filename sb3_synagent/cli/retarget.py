"""``synagent retarget``: interaction-preserving retargeting of a dataset onto our humanoid."""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_synagent.cli.options import nonnegative_float, positive_float, positive_int


def register(sub) -> None:
    p = sub.add_parser("retarget", help="retarget a dataset's clips onto the simulated humanoid")
    p.add_argument("src", type=Path, help="source dataset folder (synagent data import/synth)")
    p.add_argument("--out", required=True, type=Path, help="new dataset folder")
    p.add_argument(
        "--agent",
        default="default",
        help="the agent's body: 'default' (the template) or 10 comma-separated shape numbers",
    )
    p.add_argument(
        "--hands",
        choices=("none", "full"),
        default="full",
        help="'none' solves (and keeps) the 22 body joints only",
    )
    p.add_argument(
        "--pair",
        action="store_true",
        help="only the clips with two or more people (always solved jointly)",
    )
    p.add_argument(
        "--smooth",
        action="store_true",
        help="smooth after solving: Sobolev root, SmoothNet or low-pass rotations",
    )
    p.add_argument("--smoothnet", default=None, help="trained SmoothNet weights (with --smooth)")
    p.add_argument("--root-cutoff", type=positive_float, default=3.0, help="Sobolev cutoff, Hz")
    p.add_argument(
        "--angle-cutoff",
        type=positive_float,
        default=6.0,
        help="low-pass cutoff of the angles without SmoothNet, Hz",
    )
    p.add_argument(
        "--mesh",
        choices=("edges", "laplacian"),
        default="edges",
        help="Interact Mesh energy: tetrahedron edges (paper) or Laplacian coordinates",
    )
    p.add_argument(
        "--weights",
        choices=("uniform", "inverse_distance"),
        default="uniform",
        help="Laplacian neighbour weights",
    )
    p.add_argument(
        "--iters",
        type=positive_int,
        default=20,
        help="Levenberg-Marquardt iterations per frame (at most)",
    )
    p.add_argument(
        "--grip-depth",
        type=nonnegative_float,
        default=None,
        metavar="M",
        help="with --hands none: lay each closed hand on the object, a touching one M metres "
        "inside its surface so the PD controller squeezes what it carries (e.g. 0.02; 0: on the "
        "surface). Default: the wrists as solved (what the shipped models were trained on), "
        "the hand box piercing what it carries",
    )
    p.add_argument(
        "--sole-floor",
        action="store_true",
        help="keep the agent's soles on the floor in the solve (each foot joint at least its "
        "flat sole's height, and as high above it as the source's foot is above its own "
        "lowest), not only its joints above it: without it a source person shorter than the "
        "agent sinks the agent's feet into the floor and a taller one lifts them off it. "
        "Default off (what the shipped models were trained on)",
    )
    p.add_argument(
        "--scale-heights",
        action="store_true",
        help="build the Interact Mesh on each source person's heights scaled by the agent's "
        "leg length over theirs (the object and the touching hands' places on it unchanged): "
        "without it the agent keeps a shorter source person's pelvis height and walks "
        "crouched. Default off (what the shipped models were trained on)",
    )
    p.add_argument("--workers", type=positive_int, default=1, help="clips retargeted in parallel")
    p.add_argument("--clips", nargs="+", default=None, help="only these clips")
    p.add_argument(
        "--strict", action="store_true", help="stop at the first failed clip (nothing is written)"
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a retargeted dataset of ours already in --out (only its own files)",
    )
    p.set_defaults(func=cmd_retarget)


def parse_agent(spec: str):
    if spec == "default":
        return None
    try:
        values = [float(v) for v in spec.split(",")]
    except ValueError:
        values = []
    if len(values) != 10:
        raise ValueError(f"--agent: expected 'default' or 10 comma-separated numbers, got {spec!r}")
    import numpy as np

    from sb3_synagent.body.shape import check_shape

    return check_shape(np.asarray(values))


def cmd_retarget(args: argparse.Namespace) -> int:
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.motion.dataset import Dataset
    from sb3_synagent.retarget.batch import retarget_dataset
    from sb3_synagent.retarget.direct import direct_clip
    from sb3_synagent.retarget.figure import compare_figure
    from sb3_synagent.retarget.pipeline import RetargetConfig
    from sb3_synagent.retarget.report import format_summary
    from sb3_synagent.retarget.smoothing import SmoothConfig
    from sb3_synagent.retarget.solver import SolverConfig

    if args.smoothnet and not args.smooth:
        raise ValueError("--smoothnet needs --smooth")
    shape = parse_agent(args.agent)
    config = RetargetConfig(
        hands=args.hands,
        mesh_form=args.mesh,
        mesh_weights=args.weights,
        solver=SolverConfig(iters=args.iters),
        grip_depth=args.grip_depth,
        sole_floor=args.sole_floor,
        scale_heights=args.scale_heights,
    )
    smooth = (
        SmoothConfig(args.root_cutoff, args.angle_cutoff, args.smoothnet) if args.smooth else None
    )
    report = retarget_dataset(
        args.src,
        args.out,
        shape,
        config,
        smooth,
        args.workers,
        args.pair,
        args.strict,
        args.clips,
        overwrite=args.overwrite,
    )
    print(format_summary(report.summary()))
    print(f"wrote {len(report.written)} clip(s) to {args.out}; {len(report.failures)} failed")
    for name, why in report.failures:
        print(f"  {name}: {why}")
    if report.written:
        src, out = Dataset.load(args.src), Dataset.load(args.out)
        name = report.written[0]
        clip = src.clip(name)
        skels = [Skeleton.from_shape(shape, args.hands)] * clip.n_agents
        png = compare_figure(
            Path(args.out) / "retarget_compare.png",
            [
                ("source", clip),
                ("direct", direct_clip(clip, skels)),
                ("retargeted", out.clip(name)),
            ],
            src.object_asset(clip.object_name).surface_points,
        )
        print(f"report: {Path(args.out) / 'retarget_report.json'}; figure: {png}")
    return 0
