"""Lift excerpts: the onset frame and the window, on a hand-made clip."""

import numpy as np
import pytest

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


def _carried(clip, up, down, height=1.0, speed=0.05):
    """The object lifted from frame ``up`` (``speed`` m a frame) to ``height``, carried, then
    from frame ``down`` lowered at the same rate back to its first height and left there."""
    z = np.zeros(clip.n_frames)
    for t in range(clip.n_frames):
        z[t] = min(height, speed * max(0, t - up + 1))
        if t >= down:
            z[t] = max(0.0, height - speed * (t - down))
    pos = clip.object_pos.copy()
    pos[:, 2] = clip.object_pos[0, 2] + z
    from dataclasses import replace

    return replace(clip, object_pos=pos)


def test_set_down_onset_is_the_first_frame_5_cm_below_the_carried_height(agent_dataset):
    from sb3_synagent.motion.excerpt import set_down_onset

    clip = _carried(agent_dataset.clip(agent_dataset.names()[0]).frames(0, 200), 20, 120)
    onset = lift_onset(clip)  # 5 cm a frame: 5 cm at frame 20, the first above 2 cm
    assert onset == 20
    # frame 120 at 1.0 m, 121 at 0.95 (within 5 cm), 122 at 0.90: the way down has begun
    assert set_down_onset(clip, onset) == 122
    part = excerpt(clip, seconds=5.0, lead=0.5, before_set_down=True)
    assert part.meta["excerpt"]["start"] == 5 and part.meta["excerpt"]["stop"] == 122
    assert part.meta["excerpt"]["set_down_onset"] == 122 and part.n_frames == 117
    assert part.object_pos[-1, 2] - clip.object_pos[0, 2] == pytest.approx(0.95)
    # without the option, the same window runs 5 s on into the put-down
    assert excerpt(clip, seconds=5.0, lead=0.5).n_frames == 151


def test_an_object_not_put_back_down_is_not_cut_and_one_set_down_early_is_skipped(agent_dataset):
    from sb3_synagent.motion.excerpt import set_down_onset

    base = agent_dataset.clip(agent_dataset.names()[0]).frames(0, 200)
    held = _carried(base, 20, 10_000)  # never lowered
    assert set_down_onset(held, 20) is None
    assert excerpt(held, 3.0, 0.5, before_set_down=True).n_frames == 91
    on_table = _carried(base, 20, 120)
    on_table.object_pos[122:, 2] = on_table.object_pos[0, 2] + 0.7  # set on a table at 0.7 m
    assert set_down_onset(on_table, 20) is None
    early = _carried(base, 20, 60)  # down again at frame 60, before a start 3 s after the lift
    assert excerpt(early, 2.0, lead=-3.0, before_set_down=True) is None
    assert excerpt(early, 2.0, lead=-3.0) is not None


def test_excerpt_dataset_records_the_option_only_when_set(agent_dataset, tmp_path):
    plain, _ = excerpt_dataset(agent_dataset.root, tmp_path / "a", seconds=3.0, max_agents=1)
    cut, _ = excerpt_dataset(
        agent_dataset.root, tmp_path / "b", seconds=3.0, max_agents=1, before_set_down=True
    )
    assert "before_set_down" not in plain.created_by["excerpt"]
    assert cut.created_by["excerpt"]["before_set_down"] is True
