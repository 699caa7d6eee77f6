import numpy as np
import pytest

from sb3_synagent.body.skeleton import BODY_NAMES
from sb3_synagent.motion import AgentMotion, Clip
from sb3_synagent.motion.augment import duplicate_agent
from sb3_synagent.motion.quality import clip_quality, foot_skate


def _standing_clip(t=10):
    pos = np.zeros((t, 52, 3))
    pos[:, :, 2] = 0.5
    quat = np.tile([1.0, 0, 0, 0], (t, 52, 1))
    agent = AgentMotion(BODY_NAMES, pos, quat, np.full((t, 52), -1, np.int8))
    obj = np.tile([2.0, 0.0, 0.1], (t, 1))
    return Clip("c", 30.0, [agent], "box", obj, np.tile([1.0, 0, 0, 0], (t, 1)))


def test_foot_skate_hand_worked():
    pos = np.zeros((5, 2, 3))
    pos[:, 0, 0] = np.arange(5) * 0.01  # slides 1 cm per frame on the floor
    pos[:, 1, 2] = [0.0, 0.2, 0.4, 0.2, 0.0]  # lifts off: no stance step counted
    skate, n = foot_skate(pos, [0, 1])
    assert n == 4 and skate == pytest.approx(0.01)


def test_penetration_and_floating_hand_worked():
    clip = _standing_clip()
    clip.agents[0].body_pos[3, 7, 2] = -0.012  # a joint 12 mm below the floor
    points = np.array([[0, 0, -0.1], [0, 0, 0.1]])  # object lowest point 0.0 m ... frame 0-4
    clip.object_pos[5:, 2] = 0.15  # ... then 5 cm up without being held
    q = clip_quality(clip, points)
    assert q.ground_penetration_mm == pytest.approx(12.0)
    assert q.object_floating_pct == pytest.approx(50.0)
    clip.object_pos[:, 2] = 0.09
    assert clip_quality(clip, points).object_penetration_mm == pytest.approx(10.0)


def test_duplicate_in_place_and_with_offset():
    clip = _standing_clip()
    clip.agents[0].contact[:, 17] = 1
    same = duplicate_agent(clip)
    assert same.n_agents == 2 and same.name == "c_dup"
    np.testing.assert_array_equal(same.agents[1].body_pos, clip.agents[0].body_pos)
    np.testing.assert_array_equal(same.agents[1].contact, clip.agents[0].contact)
    moved = duplicate_agent(clip, rng=np.random.default_rng(0), max_offset=0.5)
    shift = moved.agents[1].body_pos - clip.agents[0].body_pos
    assert np.allclose(shift[..., 2], 0) and 0 < np.linalg.norm(shift[0, 0]) <= 0.5
    np.testing.assert_allclose(shift, np.broadcast_to(shift[0, 0], shift.shape))  # rigid shift
    assert (moved.agents[1].contact[:, 17] == 0).all()  # old +1 labels are no longer true
    relabelled = duplicate_agent(clip, offset=np.array([1.5, 0.0]), surface_points=np.zeros((1, 3)))
    assert (relabelled.agents[1].contact == -1).all()  # 0.64 m from the object: must not touch
    with pytest.raises(ValueError, match="needs 1"):
        duplicate_agent(same)
