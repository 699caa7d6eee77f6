"""Layer 2, the data: make the synthetic dataset, read a clip, check its quality."""

import tempfile
from pathlib import Path

from sb3_synagent.motion import Dataset
from sb3_synagent.motion.augment import duplicate_agent
from sb3_synagent.motion.quality import clip_quality, format_table, summarize
from sb3_synagent.motion.synthetic import synthesize

out = Path(tempfile.mkdtemp()) / "synthetic"
# Two subject shapes, one solo clip each, and one two-person carry.
synthesize(out, seed=0, subjects=["subj_tall", "agent"], solo_per_subject=1, pairs=1)

ds = Dataset.load(out)
clip = ds.clip(ds.names()[0])
print(
    f"{clip.name}: {clip.n_agents} agent(s), {clip.n_frames} frames at {clip.fps:g} fps, "
    f"object {clip.object_name}"
)

# Stage I augmentation: the same person twice, the twin 30 cm to the side.
twins = duplicate_agent(clip, offset=[0.0, 0.3])
print(f"duplicated: {twins.n_agents} agents")

rows = [clip_quality(c, ds.object_asset(c.object_name).surface_points) for c in ds.iter_clips()]
print(format_table(rows, summarize(rows)))
