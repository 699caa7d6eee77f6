"""Layer 3, retargeting: a clip made on a stockier body, onto the agent, scored against direct
transfer (copying the joint rotations)."""

import tempfile
from pathlib import Path

import numpy as np

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.skeleton import HAND_BODIES
from sb3_synagent.motion import Dataset
from sb3_synagent.motion.synthetic import synthesize
from sb3_synagent.retarget.batch import score_motion
from sb3_synagent.retarget.direct import direct_clip
from sb3_synagent.retarget.palms import convex_solids
from sb3_synagent.retarget.pipeline import RetargetConfig, retarget_clip
from sb3_synagent.retarget.report import format_summary, part_planes, summarize
from sb3_synagent.retarget.shape_fit import fit_shape, humanoid_tpose

out = Path(tempfile.mkdtemp()) / "synthetic"
synthesize(out, seed=0, subjects=["subj_stocky"], solo_per_subject=1, pairs=0)
ds = Dataset.load(out)
clip = ds.clip(ds.names()[0])
source = clip.agents[0]
grasp = int(np.argmax((source.contact[:, [source.body_index(h) for h in HAND_BODIES]] == 1).any(1)))
clip = clip.frames(max(grasp - 20, 0), grasp + 40)  # reach, grasp, lift
asset = ds.object_asset(clip.object_name)

# the bridge body recovers the source's shape from its T-pose
fit = fit_shape(*humanoid_tpose(source.shape, "none"), align=False)
print(f"source shape fitted, residual {100 * fit.mean_residual:.4f} cm")

config = RetargetConfig(hands="none")
planes, solids = part_planes(asset), convex_solids(asset)  # closed hands laid on the object
result = retarget_clip(
    clip, asset.surface_points, None, config, object_planes=planes, object_solids=solids
)
print(f"retargeted {clip.n_frames} frames at {result.fps:.0f} frames/s")
direct = direct_clip(clip, [Skeleton.from_shape(None, "none")])
rows = [
    score_motion(clip, direct, asset, result, config, planes, "direct"),
    score_motion(clip, result.clip, asset, result, config, planes, "retargeted", result.fps),
]
print(format_summary(summarize(rows)))
