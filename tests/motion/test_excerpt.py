"""Lift excerpts: the onset frame and the window, on a hand-made clip."""

import numpy as np

from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.motion.excerpt import excerpt, excerpt_dataset, lift_onset


def _lifted(clip, onset):
    z = np.full(clip.n_frames, clip.object_pos[0, 2])
    z[onset:] += 0.01 * np.arange(1, clip.n_frames - onset + 1)  # 1 cm per frame after onset
    pos = clip.object_pos.copy()
    pos[:, 2] = z
    from dataclasses import replace

    return replace(clip, object_pos=pos)


def test_onset_and_window(agent_dataset):
    clip = _lifted(agent_dataset.clip(agent_dataset.names()[0]).frames(0, 200), 120)
    assert lift_onset(clip, rise=0.025) == 122  # 3 cm at frame 122: the first above 2.5 cm
    part = excerpt(clip, seconds=2.0, lead=1.0, rise=0.025)
    assert part.n_frames == 61
    assert part.meta["excerpt"]["start"] == 122 - 30
    np.testing.assert_array_equal(part.object_pos, clip.object_pos[92:153])


def test_window_moves_back_at_the_clip_end_and_unlifted_clips_are_skipped(agent_dataset):
    clip = _lifted(agent_dataset.clip(agent_dataset.names()[0]).frames(0, 100), 90)
    part = excerpt(clip, seconds=2.0, lead=0.5, rise=0.025)
    assert part.meta["excerpt"]["stop"] == 100 and part.n_frames == 61
    flat = agent_dataset.clip(agent_dataset.names()[0]).frames(0, 30)
    flat.object_pos[:] = flat.object_pos[0]
    assert excerpt(flat, 1.0) is None


def test_excerpt_dataset_writes_a_loadable_dataset(agent_dataset, tmp_path):
    ds, skipped = excerpt_dataset(agent_dataset.root, tmp_path / "ex", seconds=3.0, max_agents=1)
    loaded = Dataset.load(tmp_path / "ex")
    assert loaded.names() == ds.names() and len(ds) + len(skipped) == 2
    for entry in loaded.clips:
        assert entry.n_frames == 91 and entry.n_agents == 1
        loaded.clip(entry.name)
