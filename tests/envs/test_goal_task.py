"""The goal task (the CooHOI-style baseline): its geometry and reward against hand-worked
values, and a scene that sees only the final target."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_synagent.envs import make_scene
from sb3_synagent.envs.terms import goal as g
from sb3_synagent.envs.terms.observations import GOAL_OBS

# a 2 x 1 x 0.5 m box around the origin (object frame)
LO, HI = np.array([-1.0, -0.5, -0.25]), np.array([1.0, 0.5, 0.25])
ROT_Z90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _corners():
    pts = np.random.default_rng(0).uniform(LO, HI, (200, 3))
    return g.box_corners(np.concatenate([pts, [LO, HI]]))


def test_box_corners_faces_and_their_assignment():
    corners = _corners()
    assert corners.shape == (8, 3)
    assert {tuple(c) for c in corners} == {
        (x, y, z) for x in (-1.0, 1.0) for y in (-0.5, 0.5) for z in (-0.25, 0.25)
    }
    centres, normals = g.side_faces(corners)
    np.testing.assert_array_equal(centres, [[1, 0, 0], [-1, 0, 0], [0, 0.5, 0], [0, -0.5, 0]])
    np.testing.assert_array_equal(normals[:, :2], [[1, 0], [-1, 0], [0, 1], [0, -1]])
    # the first agent takes the nearest face (+x); the second, nearer +x too, the next free
    # one: -x is 3.5 m away, +y sqrt(2.5^2 + 0.4^2) = 2.53 m, -y sqrt(2.5^2 + 0.6^2) = 2.57 m
    roots = np.array([[3.0, 0.0, 1.0], [2.5, 0.1, 1.0]])
    faces = g.assign_faces(corners, np.zeros(3), np.eye(3), roots)
    assert faces.tolist() == [0, 2]
    # turned 90 degrees about z, +x of the object points along world +y
    faces = g.assign_faces(corners, np.zeros(3), ROT_Z90, np.array([[0.0, 3.0, 1.0]]))
    assert faces.tolist() == [0]


def test_the_goal_frame_moves_with_the_object():
    corners = _corners()
    pos, target = np.array([1.0, 2.0, 0.8]), np.array([4.0, 2.0, 0.8])
    frame = g.goal_frame(corners, np.array([0, 3]), pos, ROT_Z90, target, stand_offset=0.35)
    # face +x (object) = world +y: the held point 1 m along +y of the object, standing 0.35
    # further out, on the floor; face -y (object) = world +x, 0.5 m
    np.testing.assert_allclose(frame.held, [[1.0, 3.0, 0.8], [1.5, 2.0, 0.8]], atol=1e-12)
    np.testing.assert_allclose(frame.standing, [[1.0, 3.35, 0.0], [1.85, 2.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(frame.corners - pos, frame.target_corners - target, atol=1e-12)
    points = frame.points()
    assert points.shape == (2, g.N_GOAL_POINTS, 3)
    np.testing.assert_array_equal(points[1, 16], frame.held[1])
    np.testing.assert_array_equal(points[0, 17], frame.standing[0])


def _reward(frame, root, vel, facing, hands, obj, obj_vel, target, w=g.GoalReward()):
    total, table = g.goal_reward(
        w,
        frame,
        np.array([root]),
        np.array([vel]),
        np.array([facing]),
        np.array([hands]),
        np.asarray(obj),
        np.asarray(obj_vel),
        np.asarray(target),
    )
    return float(total[0]), dict(zip(g.GOAL_TERMS, table[0]))


def test_the_reward_walks_then_reaches_then_carries():
    corners = _corners()
    target = np.array([5.0, 0.0, 0.25])
    # the box on the floor (lowest corner at z = 0), the agent 2 m behind its standing point
    # walking toward it at 1 m/s and facing it; hands 0.5 m from the held point
    obj = np.array([0.0, 0.0, 0.25])
    frame = g.goal_frame(corners, np.array([1]), obj, np.eye(3), target, 0.35)  # -x face
    root = np.array([-3.35, 0.0, 0.9])
    hands = np.array([[-1.5, 0.1, 0.25], [-1.5, -0.1, 0.25]])
    total, terms = _reward(frame, root, [1.0, 0, 0], [1.0, 0.0], hands, obj, [0, 0, 0], target)
    assert terms["walk_pos"] == pytest.approx(np.exp(-0.5 * 2.0**2))
    assert terms["walk_vel"] == pytest.approx(1.0)
    assert terms["walk_face"] == pytest.approx(1.0)
    assert terms["hands"] == pytest.approx(np.exp(-5 * 0.5**2))
    assert terms["carry_far"] == terms["carry_near"] == terms["put_down"] == 0.0  # not lifted
    expected = 0.1 * np.exp(-2.0) + 0.1 + 0.1 + 0.4 * np.exp(-1.25)
    assert total == pytest.approx(expected)
    # standing still 1 m short, facing away: no speed (exp(-2 * 1^2)), no facing
    _, terms = _reward(
        frame, [-2.35, 0, 0.9], [0, 0, 0], [-1.0, 0.0], hands, obj, [0, 0, 0], target
    )
    assert terms["walk_vel"] == pytest.approx(np.exp(-2.0)) and terms["walk_face"] == 0.0
    # lifted 0.15 m, 0.1 m short of the target on the ground, 0.2 m above it, moving on at
    # 0.5 m/s, the agent facing it: walk terms 1, near the target (carry_far 1)
    obj = np.array([4.9, 0.0, 0.45])
    frame = g.goal_frame(corners, np.array([1]), obj, np.eye(3), target, 0.35)
    hands = np.array([frame.held[0], frame.held[0]])
    total, terms = _reward(
        frame, [3.6, 0, 0.9], [0.5, 0, 0], [1.0, 0], hands, obj, [0.5, 0, 0], target
    )
    assert terms["walk_pos"] == terms["walk_vel"] == terms["walk_face"] == 1.0
    assert terms["hands"] == pytest.approx(1.0)
    assert terms["carry_far"] == 1.0 and terms["carry_dir"] == pytest.approx(1.0)
    assert terms["carry_near"] == pytest.approx(np.exp(-10 * 0.1**2))
    assert terms["put_down"] == pytest.approx(np.exp(-10 * 0.2**2))
    expected = 0.3 + 0.4 + 0.1 + 0.2 * np.exp(-0.1) + 0.1 + 0.1 * np.exp(-0.4)
    assert total == pytest.approx(expected)
    # 2 m away at 0.2 m/s toward it: carry_far exp(-2 (0.5 - 0.2)^2), no put-down yet
    obj = np.array([3.0, 0.0, 0.45])
    frame = g.goal_frame(corners, np.array([1]), obj, np.eye(3), target, 0.35)
    _, terms = _reward(frame, [1.6, 0, 0.9], [0.2, 0, 0], [1.0, 0], hands, obj, [0.2, 0, 0], target)
    assert terms["carry_far"] == pytest.approx(np.exp(-2 * 0.3**2)) and terms["put_down"] == 0.0


@pytest.fixture(scope="module")
def pair_clip(agent_dataset):
    return next(e.name for e in agent_dataset.clips if e.n_agents == 2)


def _scene(agent_dataset, env_id="SynAgent/PairGoal-v0", **kw):
    return make_scene(env_id, dataset=str(agent_dataset.root), random_start=False, **kw)


def test_the_goal_scene_sees_only_the_final_target(agent_dataset, pair_clip):
    env = _scene(agent_dataset)
    assert env.obs_names == GOAL_OBS
    assert not [n for n in env.obs_names if n.startswith(("ref_", "dev_")) or n == "trajectory"]
    cols = env.obs_layout()["goal_points"]
    assert cols[1] - cols[0] == 3 * g.N_GOAL_POINTS
    zero = {a: np.zeros(env.action_space(a).shape) for a in env.possible_agents}

    def first_two(path):
        obs, _ = env.reset(options={"clip": pair_clip, "path": path})
        after = env.step(zero)[0]
        return [np.stack([o[a] for a in env.possible_agents]) for o in (obs, after)]

    env.reset(options={"clip": pair_clip})
    own = env.ref.object_pos.copy()
    bent = own.copy()
    bent[10:-1] += [0.3, -0.2, 0.1]  # the same start (and speed) and end, another way
    moved = own.copy()
    moved[-1] += [0.5, 0.0, 0.0]  # another end
    a, b, c = first_two(own), first_two(bent), first_two(moved)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    diff = np.flatnonzero(np.abs(a[0] - c[0]).max(axis=0) > 0)
    assert diff.size and diff.min() >= cols[0] + 3 * 8 and diff.max() < cols[0] + 3 * 16
    env.close()


def test_one_agent_plays_a_clips_first_person(agent_dataset, pair_clip):
    pair = _scene(agent_dataset)
    solo = _scene(agent_dataset, "SynAgent/SoloGoal-v0", clip_agents=[0])
    pair.reset(options={"clip": pair_clip})
    solo.reset(options={"clip": pair_clip})
    np.testing.assert_allclose(
        solo.reader.read().body_pos[0], pair.reader.read().body_pos[0], atol=1e-9
    )
    # person 0 of every clip, one- and two-person alike
    assert solo.clip_names == [e.name for e in agent_dataset.clips]
    with pytest.raises(ValueError, match="one per agent"):
        _scene(agent_dataset, "SynAgent/SoloGoal-v0", clip_agents=[0, 1])
    with pytest.raises(ValueError, match="has person 5"):
        _scene(agent_dataset, "SynAgent/SoloGoal-v0", clip_agents=[5])
    pair.close()
    solo.close()


def test_the_goal_reward_is_paid_and_named(agent_dataset, pair_clip):
    env = _scene(agent_dataset)
    env.reset(options={"clip": pair_clip})
    zero = {a: np.zeros(env.action_space(a).shape) for a in env.possible_agents}
    _, rew, _, _, infos = env.step(zero)
    info = infos["agent_0"]
    terms = np.array([info[f"reward/{k}"] for k in g.GOAL_TERMS])
    assert rew["agent_0"] == pytest.approx(float(terms @ g.GoalReward().weights()))
    assert "dev/goal_dist" in info
    traj = make_scene(
        "SynAgent/PairTrajectory-v0", dataset=str(agent_dataset.root), random_start=False
    )
    with pytest.raises(ValueError, match="goal task's points"):
        traj.set_reward_task("goal")
    with pytest.raises(ValueError, match="'imitation', 'trajectory', 'goal'"):
        traj.set_reward_task("carry")
    traj.close()
    env.close()
