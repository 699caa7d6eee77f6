"""``synagent train``: rl-zoo style training of the scenes (PPO for one agent, MAPPO for more)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("train", help="train a policy from a zoo-style hyperparameter file")
    p.add_argument("--algo", required=True, choices=("ppo", "mappo"))
    p.add_argument("--env", required=True, help="environment id, e.g. SynAgent/DuoImitation-v0")
    p.add_argument("-conf", "--conf-file", dest="conf", required=True, type=Path,
                   help="YAML hyperparameters keyed by environment id (or 'default')")
    p.add_argument("-n", "--n-timesteps", dest="n", type=int, default=None,
                   help="total environment steps (overrides the file's n_timesteps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-f", "--log-folder", dest="log_folder", type=Path, default=Path("logs"))
    p.add_argument("--save-freq", type=int, default=None,
                   help="checkpoint every this many steps (default: a tenth of the run)")
    p.add_argument("--resume", type=Path, default=None, metavar="RUN_DIR",
                   help="continue the run in RUN_DIR from its last checkpoint")
    p.set_defaults(func=cmd_train)


def cmd_train(args: argparse.Namespace) -> int:
    from sb3_synagent.training.run import train

    run = train(args.algo, args.env, args.conf, args.n, args.seed, args.log_folder,
                args.resume, args.save_freq)
    print(f"run folder: {run}")
    return 0
