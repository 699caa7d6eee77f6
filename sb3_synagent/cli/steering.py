"""``synagent steering``: the steering student from nothing (data, teacher, student, the
held-out table) from one file (:mod:`~sb3_synagent.pipeline.steering`)."""

from __future__ import annotations

import argparse

from sb3_synagent.cli.options import (
    add_stage_options,
    add_torch_threads,
    apply_torch_threads,
    run_stage_command,
)


def register(sub) -> None:
    p = sub.add_parser(
        "steering",
        help="the steering student from nothing: route carries, their teacher, the Stage III "
        "student and its held-out table, from one file",
    )
    add_stage_options(
        p,
        "steering",
        "zoo_configs/stage3_steering.yml ('steering:', the teacher's pair entry, the "
        "student's SynAgent/PairTrajectory-v0 entry and 'stage3:')",
    )
    add_torch_threads(p)
    p.set_defaults(func=cmd_steering)


def cmd_steering(args: argparse.Namespace) -> int:
    from sb3_synagent.pipeline.steering import execute_steering, plan_steering

    apply_torch_threads(args)
    plan = plan_steering(args.config, args.out, args.seed, device=args.device)
    out = run_stage_command(args, "steering", plan, execute_steering)
    if out is None:
        return 0
    print((out / "heldout" / "control.kinds.md").read_text(), end="")
    print(f"the student: {out / 'stage3' / 'student'}; held-out tables in {out / 'heldout'}")
    return 0
