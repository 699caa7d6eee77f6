"""A trajectory scene walking drawn paths (``command_paths``): when it does, and what it walks."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_synagent.common.schema import ConfigValueError
from sb3_synagent.envs import EnvConfig, make_scene
from sb3_synagent.motion.paths import start_heading

STRAIGHT = {"prob": 1.0, "length": [1.0, 1.0], "angle": 0.0, "turn_prob": 0.0, "hold": 0.5}


@pytest.fixture(scope="module")
def pair_clip(agent_dataset):
    return next(e.name for e in agent_dataset.clips if e.n_agents == 2)


def _scene(agent_dataset, pair_clip, **kw):
    kw = {"random_start": False, "clips": [pair_clip], "reward_task": "trajectory", **kw}
    return make_scene("SynAgent/PairTrajectory-v0", dataset=str(agent_dataset.root), **kw)


def test_a_drawn_line_is_walked_from_the_objects_start_along_the_heading(agent_dataset, pair_clip):
    env = _scene(agent_dataset, pair_clip)
    env.reset(seed=0)
    own = env.ref.object_pos.copy()
    assert env.command is None
    env.close()
    env = _scene(agent_dataset, pair_clip, command_paths={**STRAIGHT, "speed": [0.5, 0.5]})
    env.reset(seed=0)
    assert env.command is not None and env.command.startswith("route:1.00,+0")
    path = env.ref.object_pos
    np.testing.assert_allclose(path[0], own[0], atol=1e-12)
    a = start_heading(own)
    np.testing.assert_allclose(path[-1, :2] - own[0, :2], [np.cos(a), np.sin(a)], atol=1e-9)
    np.testing.assert_allclose(path[:, 2], own[0, 2])  # at the start's height
    # from rest at 0.27 m/s^2 to 0.5 m/s: 1.852 s and 0.463 m; the other 0.537 m at 0.5 m/s:
    # 1.074 s; 2.926 s in all is 87.8 steps at 30 Hz: 88 steps on from the start, its 89
    # targets, then the end held 0.5 s (15 more)
    assert env.ref.n_steps == 89 + 15
    env.close()


def _drawn(env, seed: int) -> bool:
    """Whether the episode of ``seed`` walks a drawn path."""
    env.reset(seed=seed)
    return env.command is not None


def test_drawn_paths_only_at_frame_0_while_the_trajectory_reward_is_paid(agent_dataset, pair_clip):
    half = {**STRAIGHT, "prob": 0.5}
    env = _scene(agent_dataset, pair_clip, command_paths=half)
    drawn = [_drawn(env, s) for s in range(60)]
    assert 15 < sum(drawn) < 45
    env.reset(options={"path": "ahead:line:0.5,0"})  # a given path is walked as given
    assert env.command is None
    env.set_reward_task("imitation")  # before Stage III's reward switch: the clip's own
    assert not any(_drawn(env, s) for s in range(20))
    env.close()
    env = _scene(agent_dataset, pair_clip, command_paths=STRAIGHT, random_start=True)
    # random starts at later frames keep the clip's own path
    starts = {}
    for s in range(40):
        _, infos = env.reset(seed=s)
        starts[infos["agent_0"]["frame"]] = env.command
    env.close()
    assert all((cmd is None) == (frame > 0) for frame, cmd in starts.items())
    assert len(starts) > 2


def test_the_option_is_checked_by_name(agent_dataset, pair_clip):
    unknown = r"field 'command_paths.length_max' is unknown \(known: accel"
    with pytest.raises(ConfigValueError, match=unknown):
        _scene(agent_dataset, pair_clip, command_paths={"length_max": 2})
    with pytest.raises(ValueError, match="only for task 'trajectory'.*'imitation'"):
        EnvConfig.from_dict(
            {"dataset": str(agent_dataset.root), "command_paths": {"prob": 1.0}}, "test"
        )
    with pytest.raises(ConfigValueError, match=r"command_paths.length: \(2, 1\) is not"):
        _scene(agent_dataset, pair_clip, command_paths={"length": [2, 1]})
