"""``synagent stage1``: solo imitation -> duplicated agents -> MAPPO, with the tables."""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_synagent.cli.options import (
    add_env_kwargs,
    add_stage_options,
    add_torch_threads,
    apply_torch_threads,
    positive_int,
    run_stage_command,
)


def register(sub) -> None:
    p = sub.add_parser(
        "stage1",
        help="Stage I: solo PPO, then two agents sharing its actor "
        "trained with MAPPO, then the imitation table",
    )
    p.add_argument("--dataset", required=True, type=Path, help="native dataset folder")
    add_stage_options(
        p, "Stage I", "zoo_configs/stage1_<size>.yml (entries for both scenes + 'stage1:')"
    )
    add_env_kwargs(
        p,
        "environment options over the file's (values read as YAML), e.g. "
        "action_mode:absolute transfer:direct",
    )
    p.add_argument(
        "--clips",
        nargs="+",
        default=None,
        help="train only these clips (default: the file's stage1.clips, else all)",
    )
    p.add_argument(
        "--steps",
        type=positive_int,
        nargs=2,
        default=None,
        metavar=("SOLO", "DUO"),
        help="environment steps of the solo and duo runs (default: the file's n_timesteps)",
    )
    add_torch_threads(p)
    p.set_defaults(func=cmd_stage1)


def cmd_stage1(args: argparse.Namespace) -> int:
    from sb3_synagent.cli.options import parse_env_kwargs
    from sb3_synagent.eval.imitation import format_table
    from sb3_synagent.pipeline.stage1 import execute_stage1, plan_stage1

    apply_torch_threads(args)
    plan = plan_stage1(
        args.dataset,
        args.config,
        args.out,
        args.seed,
        parse_env_kwargs(args.env_kwargs),
        steps=args.steps,
        clips=args.clips,
        device=args.device,
    )
    out = run_stage_command(args, "stage1", plan, execute_stage1)
    if out is None:
        return 0
    import json

    tables = json.loads((out / "imitation.json").read_text())["tables"]
    for rows in tables.values():
        for r in rows:
            for k in ("e_h_cm", "e_o_cm"):
                r[k] = float("inf") if r[k] is None else r[k]
    print(format_table(tables))
    print(f"Stage I results in {out} (imitation.csv/json/md, curves.png, stage1.json)")
    return 0
