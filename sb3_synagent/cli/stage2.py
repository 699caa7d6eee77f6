"""``synagent stage2``: the Stage I teachers distilled into one base model (DAgger)."""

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
        "stage2",
        help="Stage II: distil Stage I teachers into one base model by DAgger, with the "
        "base-vs-teacher table",
    )
    add_teachers(p, "Stage I folders (a teacher per group) or run folders (one each)")
    p.add_argument(
        "--dataset", required=True, type=Path, help="the one-person dataset they were trained on"
    )
    p.add_argument(
        "--pairs",
        type=Path,
        default=None,
        help="a two-person dataset: also adapt the base model to its scenes (part 2)",
    )
    add_stage_options(
        p,
        "Stage II",
        "zoo_configs/stage2_<size>.yml (an entry for SynAgent/DuoImitation-v0 + 'stage2:')",
    )
    p.add_argument(
        "--steps",
        type=positive_int,
        default=None,
        help="agent steps of the distillation (default: the file's n_timesteps)",
    )
    p.add_argument(
        "--adapt-steps",
        type=positive_int,
        default=None,
        help="agent steps of each adaptation run (default: the file's n_timesteps)",
    )
    add_torch_threads(p)
    p.set_defaults(func=cmd_stage2)


def cmd_stage2(args: argparse.Namespace) -> int:
    from sb3_synagent.pipeline.stage2 import execute_stage2, plan_stage2

    apply_torch_threads(args)
    plan = plan_stage2(
        args.teachers,
        args.dataset,
        args.config,
        args.out,
        args.seed,
        steps=args.steps,
        pairs=args.pairs,
        adapt_steps=args.adapt_steps,
        device=args.device,
    )
    out = run_stage_command(args, "stage2", plan, execute_stage2)
    if out is None:
        return 0
    print((out / "distillation.md").read_text(), end="")
    if (out / "adaptation.md").exists() and args.pairs is not None:
        print((out / "adaptation.md").read_text(), end="")
    print(f"Stage II results in {out} (distillation.*, adaptation.*, bc.png, stage2.json)")
    return 0
