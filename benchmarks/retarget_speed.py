"""Frames per second of Interact Mesh retargeting, this machine, one process, one thread.

One person + object and two people + object, hands off (22 bodies) and on (52), on synthetic
clips made on bodies other than the agent's (the 'tall' and 'stocky' subjects), retargeted onto
the template agent. Times the whole clip as `synagent retarget` runs it: mesh building, solve,
the closed hands laid on the object (hands off, with --grip-depth), output FK.

    python benchmarks/retarget_speed.py [--frames 150] [--dataset DIR]
"""

from __future__ import annotations

import argparse
import tempfile

import torch

from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.motion.synthetic import synthesize
from sb3_synagent.retarget.palms import convex_solids
from sb3_synagent.retarget.pipeline import RetargetConfig, retarget_clip
from sb3_synagent.retarget.report import part_planes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150, help="frames per clip timed")
    parser.add_argument("--dataset", default=None, help="default: a fresh synthetic one")
    args = parser.parse_args()
    torch.set_num_threads(1)
    root = args.dataset or f"{tempfile.mkdtemp()}/bench"
    if args.dataset is None:
        synthesize(root, seed=3, subjects=["subj_tall", "subj_stocky"], solo_per_subject=1, pairs=1)
    ds = Dataset.load(root)
    print(f"{'scene':<28} {'hands':<5} {'frames':>6} {'seconds':>8} {'frames/s':>9}")
    for people in (1, 2):
        clip = next(c for c in ds.iter_clips() if c.n_agents == people)
        clip = clip.frames(0, args.frames)
        asset = ds.object_asset(clip.object_name)
        planes, solids = part_planes(asset), convex_solids(asset)
        for hands, grip in (("none", None), ("none", 0.02), ("full", None)):
            res = retarget_clip(
                clip,
                asset.surface_points,
                None,
                RetargetConfig(hands=hands, grip_depth=grip),
                object_planes=planes,
                object_solids=solids,
            )
            label = f"{people} person{'s' if people > 1 else ''} + {clip.object_name}"
            what = hands if grip is None else f"{hands}, hands laid (--grip-depth {grip})"
            print(f"{label:<28} {what:<5} {clip.n_frames:>6} {res.seconds:>8.2f} {res.fps:>9.1f}")


if __name__ == "__main__":
    main()
