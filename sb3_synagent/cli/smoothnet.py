"""``synagent smoothnet train``: fit the rotation smoother on our own clips."""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_synagent.cli.options import positive_float, positive_int


def register(sub) -> None:
    p = sub.add_parser("smoothnet", help="the SmoothNet rotation smoother")
    ssub = p.add_subparsers(dest="smoothnet_command", required=True)
    t = ssub.add_parser("train", help="train SmoothNet on clean clips with synthetic jitter")
    t.add_argument(
        "--dataset",
        type=Path,
        nargs="+",
        required=True,
        help="dataset folder(s) whose clips have joint angles",
    )
    t.add_argument("--out", type=Path, required=True, help="weights file to write (.pt)")
    t.add_argument("--steps", type=positive_int, default=2000)
    t.add_argument("--batch", type=positive_int, default=256)
    t.add_argument("--noise", type=float, default=0.03, help="jitter, radians")
    t.add_argument("--spikes", type=float, default=0.01, help="fraction of values spiked")
    t.add_argument("--lr", type=positive_float, default=1e-3)
    t.add_argument("--seed", type=int, default=0)
    t.set_defaults(func=cmd_train)


def cmd_train(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from sb3_synagent.motion.dataset import Dataset
    from sb3_synagent.retarget.smoothnet import save_trained, train

    sequences = []
    for root in args.dataset:
        for clip in Dataset.load(root).iter_clips():
            for a in clip.agents:
                if a.joint_angles is not None:
                    sequences.append(a.joint_angles.reshape(len(a.joint_angles), -1))
    if not sequences:
        raise ValueError(f"{args.dataset[0]}: no clip with joint angles to learn from")
    settings = {k: v for k, v in vars(args).items() if k not in ("func",)}
    settings = json.loads(json.dumps(settings, default=str))
    net, figures = train(
        sequences, args.steps, args.batch, args.noise, args.spikes, args.lr, args.seed
    )
    save_trained(net, args.out, figures, **settings)
    print(
        f"wrote {args.out}: {len(sequences)} sequences, "
        f"{sum(len(s) for s in sequences)} frames, {np.int64(figures['windows'])} windows"
    )
    print(
        f"held-out windows: error {figures['val_input_error']:.4f} -> "
        f"{figures['val_output_error']:.4f} rad, acceleration error "
        f"{figures['val_input_accel_error']:.4f} -> {figures['val_output_accel_error']:.4f}"
    )
    return 0
