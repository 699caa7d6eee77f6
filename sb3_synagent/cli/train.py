"""``synagent train``: rl-zoo style training of the scenes (PPO for one agent, MAPPO for more)."""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_synagent.cli.options import (
    add_device,
    add_env_kwargs,
    add_torch_threads,
    apply_torch_threads,
    nonnegative_int,
    positive_int,
)


def register(sub) -> None:
    p = sub.add_parser("train", help="train a policy from a zoo-style hyperparameter file")
    p.add_argument("--algo", required=True, choices=("ppo", "mappo"))
    p.add_argument("--env", required=True, help="environment id, e.g. SynAgent/DuoImitation-v0")
    p.add_argument(
        "-conf",
        "--conf-file",
        dest="conf",
        required=True,
        type=Path,
        help="YAML hyperparameters keyed by environment id (or 'default')",
    )
    p.add_argument(
        "-n",
        "--n-timesteps",
        dest="n",
        type=positive_int,
        default=None,
        help="total environment steps (overrides the file's n_timesteps)",
    )
    p.add_argument("--seed", type=int, default=0)
    add_env_kwargs(
        p,
        "environment options over the file's env_kwargs (values read as "
        "YAML), e.g. dataset:runs/demo/data action_mode:residual",
    )
    p.add_argument("-f", "--log-folder", dest="log_folder", type=Path, default=Path("logs"))
    p.add_argument(
        "-P",
        "--progress",
        dest="progress",
        action="store_true",
        default=True,
        help="progress bar (rl-zoo's flag; the bar is on by default)",
    )
    p.add_argument(
        "--no-progress", dest="progress", action="store_false", help="no progress bar (logs only)"
    )
    p.add_argument(
        "--save-freq",
        type=positive_int,
        default=None,
        help="checkpoint every this many steps (default: a tenth of the run)",
    )
    p.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="RUN_DIR",
        help="continue the run in RUN_DIR from its last checkpoint",
    )
    add_torch_threads(p)
    add_device(p)
    o = p.add_argument_group("hyperparameter search (Optuna)")
    o.add_argument(
        "-optimize",
        "--optimize-hyperparameters",
        dest="optimize",
        action="store_true",
        help="run an Optuna sweep instead of one training",
    )
    o.add_argument("--n-trials", type=positive_int, default=10)
    o.add_argument(
        "--n-jobs", type=positive_int, default=1, help="trials run in parallel (threads)"
    )
    o.add_argument(
        "--n-evaluations",
        type=positive_int,
        default=4,
        help="evaluations per trial (every clip from frame 0), reported to the pruner",
    )
    o.add_argument("--sampler", choices=("tpe", "random"), default="tpe")
    o.add_argument("--pruner", choices=("median", "halving", "none"), default="median")
    o.add_argument(
        "--storage",
        default=None,
        help="study storage URL (default: sqlite file in the log folder); an RDB URL "
        "shares one study between machines",
    )
    o.add_argument("--study-name", default=None)
    o.add_argument(
        "--max-total-trials",
        type=positive_int,
        default=None,
        help="stop once the study has this many finished trials over all workers (each "
        "worker runs at most --n-trials)",
    )
    o.add_argument(
        "--heartbeat",
        type=nonnegative_int,
        default=60,
        metavar="SECONDS",
        help="seconds between a running trial's heartbeats: a trial whose worker died is "
        "marked failed after twice that (0: no heartbeats)",
    )
    p.set_defaults(func=cmd_train)


def cmd_train(args: argparse.Namespace) -> int:
    from sb3_synagent.cli.options import parse_env_kwargs
    from sb3_synagent.training.run import train

    apply_torch_threads(args)
    if args.optimize:
        from sb3_synagent.training.optimize import optimize

        if args.n is None:
            raise ValueError("-optimize needs -n: the steps each trial trains for")
        study = optimize(
            args.algo,
            args.env,
            args.conf,
            args.n_trials,
            args.n,
            args.log_folder,
            args.n_jobs,
            args.sampler,
            args.pruner,
            args.storage,
            args.study_name,
            args.seed,
            parse_env_kwargs(args.env_kwargs),
            args.n_evaluations,
            device=args.device,
            heartbeat=args.heartbeat,
            max_total_trials=args.max_total_trials,
        )
        done = [t for t in study.trials if t.state == t.state.COMPLETE]
        print(f"study '{study.study_name}': {len(study.trials)} trial(s), {len(done)} complete")
        if done:
            print(f"best value {study.best_value:.5f} with {study.best_params}")
        return 0

    run = train(
        args.algo,
        args.env,
        args.conf,
        args.n,
        args.seed,
        args.log_folder,
        args.resume,
        args.save_freq,
        progress=args.progress,
        env_overrides=parse_env_kwargs(args.env_kwargs),
        device=args.device,
    )
    print(f"run folder: {run}")
    return 0
