"""``synagent stage3``: the trajectory-conditioned cVAE student distilled from the imitation
teachers, its ablations and the control table."""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_synagent.cli.options import (
    add_stage_options,
    add_teachers,
    add_torch_threads,
    apply_torch_threads,
    positive_int,
    run_stage_command,
)


def register(sub) -> None:
    p = sub.add_parser(
        "stage3",
        help="Stage III: distil Stage I/II teachers into the trajectory-conditioned cVAE "
        "(DAgger + PPO, reward switch), with its ablations and the control table",
    )
    add_teachers(p, "Stage I folders (a teacher per group) or run folders (Stage II pi^m runs)")
    p.add_argument(
        "--dataset",
        required=True,
        type=Path,
        help="the dataset holding every teacher's clips (trained along their object paths)",
    )
    add_stage_options(
        p,
        "Stage III",
        "zoo_configs/stage3_<size>.yml (an entry for SynAgent/PairTrajectory-v0 + 'stage3:')",
    )
    p.add_argument(
        "--steps",
        type=positive_int,
        default=None,
        help="agent steps of every run (default: the file's n_timesteps)",
    )
    add_torch_threads(p)
    p.set_defaults(func=cmd_stage3)


def cmd_stage3(args: argparse.Namespace) -> int:
    from sb3_synagent.pipeline.stage3 import execute_stage3, plan_stage3

    apply_torch_threads(args)
    plan = plan_stage3(
        args.teachers,
        args.dataset,
        args.config,
        args.out,
        args.seed,
        steps=args.steps,
        device=args.device,
    )
    out = run_stage_command(args, "stage3", plan, execute_stage3)
    if out is None:
        return 0
    print((out / "control.md").read_text(), end="")
    print(f"Stage III results in {out} (control.*, stage3.json, a folder per run)")
    return 0
