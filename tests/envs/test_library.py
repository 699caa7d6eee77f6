"""The scene library: one scene per object (and agent shapes), one reference per clip."""

from __future__ import annotations

import pytest

from sb3_synagent.envs.config import EnvConfig
from sb3_synagent.envs.library import SceneLibrary
from sb3_synagent.motion.dataset import Dataset


def test_scenes_per_object_and_references_per_clip_are_made_once(agent_dataset):
    root = str(agent_dataset.root)
    config = EnvConfig(root, n_agents=2, duplicate=True, hands="none")
    lib = SceneLibrary(config, Dataset.load(root))
    assert lib.clip_names == [e.name for e in agent_dataset.clips]  # solo ones duplicated
    episodes = [lib.load(n) for n in lib.clip_names]
    assert len(lib.scenes) == len({e.clip.object_name for e in episodes})
    assert all(e.clip.n_agents == 2 for e in episodes)
    again = lib.load(lib.clip_names[0])
    assert again.ref is episodes[0].ref and again.scene is episodes[0].scene
    pairs = SceneLibrary(EnvConfig(root, n_agents=2, hands="none"), Dataset.load(root))
    assert pairs.clip_names == [e.name for e in agent_dataset.clips if e.n_agents == 2]
    with pytest.raises(KeyError, match="no clip named 'nope'"):
        SceneLibrary(EnvConfig(root, clips=("nope",)), Dataset.load(root))
