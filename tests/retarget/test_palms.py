"""Laying the closed hands on the object (retarget/palms.py) against hand-worked poses."""

import numpy as np
import pytest


def _cube_planes(half: float) -> list[np.ndarray]:
    normals = np.vstack([np.eye(3), -np.eye(3)])
    return [np.hstack([normals, -half * np.ones((6, 1))])]  # n . x - half <= 0 inside


def test_signed_distance_of_a_cube_and_of_two_parts():
    from sb3_synagent.retarget.palms import signed_distance

    planes = _cube_planes(0.5)
    pts = np.array([[0.0, 0.0, 0.0], [1.5, 0.0, 0.0], [0.2, -0.4, 0.1], [0.0, 0.0, 0.7]])
    np.testing.assert_allclose(signed_distance(pts, planes), [-0.5, 1.0, -0.1, 0.2])
    shifted = [np.hstack([p[:, :3], p[:, 3:] - p[:, :3] @ [[2.0], [0.0], [0.0]]]) for p in planes]
    # a second cube centred at x = 2: the point at x = 1.5 is 0 from both faces, inside neither
    np.testing.assert_allclose(signed_distance(pts[1:2], planes + shifted), [0.0], atol=1e-12)
    np.testing.assert_allclose(signed_distance(np.array([[2.0, 0, 0]]), planes + shifted), [-0.5])


def test_edge_points_lie_on_the_twelve_edges_of_a_box():
    from sb3_synagent.objects.catalogue import make_object
    from sb3_synagent.retarget.palms import edge_points

    asset = make_object("box_large")  # 0.6 x 0.45 x 0.42 m
    half = np.array([0.3, 0.225, 0.21])
    pts = edge_points(asset, spacing=0.01)
    on_face = np.isclose(np.abs(pts), half, atol=1e-6)
    assert (on_face.sum(axis=1) >= 2).all()  # every point on two faces at once: an edge
    # each of the 12 edges sampled at most 1 cm apart, ends included
    assert len(pts) >= 4 * sum(int(np.ceil(2 * h / 0.01)) + 1 for h in half)
    assert np.abs(pts).max(axis=0) == pytest.approx(half, abs=1e-6)


def _pierced(grip_depth: float):
    """A T-posed agent whose left fingers point 30 degrees down into the large box, whose top
    face is where the palm of a level hand lies; the hand labelled touching. Returns the
    angles before and after place_palms, the palm points' signed distances of both, ..."""
    from sb3_synagent.body.geoms import hand_box_points
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.objects.catalogue import make_object
    from sb3_synagent.retarget.palms import (
        edge_points,
        hand_overlap,
        place_palms,
        signed_distance,
    )
    from sb3_synagent.retarget.report import part_planes

    skel = Skeleton.from_shape(None, "none")
    k = skel.names.index("L_Wrist")
    angles = np.zeros((3, len(skel.names) - 1, 3))
    angles[:, k - 1, 0] = np.deg2rad(-30.0)  # about x: the fingers (+y) tip down
    root = np.zeros((3, 3))
    root_quat = np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
    pos, _ = skel.forward_angles(root, root_quat, angles)
    points, palm = hand_box_points(skel.shape)
    asset = make_object("box_large")  # 0.6 x 0.45 x 0.42 m, centred on its origin
    level_palm_z = pos[0, k, 2] + points[palm, 2].max()  # the palm of an unbent hand
    centre = pos[0, k] + np.array([0.0, 0.08, level_palm_z - pos[0, k, 2] - 0.21])
    object_pos, object_rot = np.tile(centre, (3, 1)), np.tile(np.eye(3), (3, 1, 1))
    planes, edges = part_planes(asset), edge_points(asset)
    touching = np.ones((3, 2), bool)
    fixed = place_palms(
        skel, root, root_quat, angles, touching, object_pos, object_rot, planes, edges, grip_depth
    )

    def palm_sd(a):
        _, rot = skel.forward_angles(root, root_quat, a)
        world = pos[:, k, None] + np.einsum("tij,pj->tpi", rot[:, k], points)
        return signed_distance(world - centre, planes)

    def overlap(a):  # what the retargeting report reads, (T, 2)
        p, rot = skel.forward_angles(root, root_quat, a)
        return hand_overlap(
            skel.names, skel.parents, p, rot, skel.shape, object_pos, object_rot, planes, edges
        )

    fixed_overlap = overlap(fixed)
    assert overlap(angles)[:, 0].min() > 0.05 and (overlap(angles)[:, 1] == 0).all()
    assert fixed_overlap[:, 0] == pytest.approx(-palm_sd(fixed).min(axis=1), abs=2e-3)
    return angles, fixed, palm_sd(angles), palm_sd(fixed), palm, pos, skel, root, root_quat


def test_a_hand_piercing_the_object_is_laid_on_it_and_no_joint_moves():
    angles, fixed, before, after, palm, pos, skel, root, root_quat = _pierced(0.0)
    assert -before.min() > 0.05  # the fingertips 5+ cm inside
    assert -after.min() < 0.005  # at most the grid's half millimetres of overlap
    assert np.abs(after[:, palm]).mean() < 0.005  # the palm on the top face
    moved, _ = skel.forward_angles(root, root_quat, fixed)
    np.testing.assert_array_equal(moved, pos)  # a leaf wrist: no joint moves
    changed = np.flatnonzero(np.abs(fixed - angles).sum(axis=(0, 2)))
    assert list(changed) == [skel.names.index("L_Wrist") - 1]
    np.testing.assert_array_equal(fixed[1], fixed[0])  # a still pose stays still


def test_a_grip_depth_presses_the_palm_that_far_in():
    _, _, _, after, palm, *_ = _pierced(0.02)
    assert -after.min() == pytest.approx(0.02, abs=0.004)  # overlap up to the grip depth
    assert after[:, palm].mean() < -0.005  # the palm pressed in, not resting on the face


def test_a_hand_off_the_object_keeps_its_angles():
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.retarget.palms import place_palms

    skel = Skeleton.from_shape(None, "none")
    rng = np.random.default_rng(0)
    angles = rng.uniform(-0.3, 0.3, (4, len(skel.names) - 1, 3))
    far = np.tile([5.0, 5.0, 0.5], (4, 1))
    fixed = place_palms(
        skel,
        np.zeros((4, 3)) + [0, 0, 1.0],
        np.tile([1.0, 0.0, 0.0, 0.0], (4, 1)),
        angles,
        np.zeros((4, 2), bool),
        far,
        np.tile(np.eye(3), (4, 1, 1)),
        _cube_planes(0.2),
        np.zeros((0, 3)),
    )
    np.testing.assert_array_equal(fixed, angles)


def test_grip_depth_lays_a_retargeted_pair_carrys_hands_and_moves_no_joint(tmp_path):
    """A synthetic pair carry (the short subject, whose closed hands pierced the long box by
    up to 11 cm) retargeted as solved and with ``grip_depth`` 2 cm: the same joints, only the
    wrists turned, and the hands' overlap with the box on touching frames from several
    centimetres down to the grip depth."""
    from sb3_synagent.body.skeleton import HAND_BODIES, parent_indices
    from sb3_synagent.common.rotations import quat_to_matrix
    from sb3_synagent.motion.synthetic import synthesize
    from sb3_synagent.retarget.palms import edge_points, hand_overlap
    from sb3_synagent.retarget.pipeline import RetargetConfig, retarget_clip
    from sb3_synagent.retarget.report import part_planes

    ds = synthesize(
        tmp_path / "people", seed=11, solo_per_subject=0, pairs=1, pair_objects=["box_long"],
        routes=["1,0,1,0,1"], branch_speeds=[0.6],
    )  # fmt: skip
    clip = next(ds.iter_clips())
    on = clip.agents[1].contact[:, [clip.agents[1].body_index(h) for h in HAND_BODIES]] == 1
    middle = int(np.flatnonzero(on.all(axis=1))[len(np.flatnonzero(on.all(axis=1))) // 2])
    clip = clip.frames(middle, middle + 6)  # carrying
    asset = ds.object_asset(clip.object_name)
    planes, edges = part_planes(asset), edge_points(asset)

    def run(grip):
        config = RetargetConfig(hands="none", grip_depth=grip)
        res = retarget_clip(
            clip, asset.surface_points, None, config, object_planes=planes, object_edges=edges
        )
        return res.clip

    def overlap(c):
        return np.concatenate([
            hand_overlap(a.body_names, parent_indices(tuple(a.body_names)), a.body_pos,
                         quat_to_matrix(a.body_quat), a.shape, c.object_pos,
                         quat_to_matrix(c.object_quat), planes, edges)
            for a in c.agents
        ])  # fmt: skip

    solved, laid = run(None), run(0.02)
    assert laid.meta["retarget"]["grip_depth"] == 0.02
    assert solved.meta["retarget"]["grip_depth"] is None
    for a, b in zip(solved.agents, laid.agents):
        np.testing.assert_allclose(a.body_pos, b.body_pos, atol=1e-9)
        moved = np.flatnonzero(np.abs(a.joint_angles - b.joint_angles).sum(axis=(0, 2)) > 0)
        assert {a.body_names[i + 1] for i in moved} <= set(HAND_BODIES)
    assert overlap(solved).max() > 0.04
    assert overlap(laid).max() == pytest.approx(0.02, abs=0.004)


def test_nearby_planes_leave_every_signed_distance_within_the_radius_unchanged():
    """Two random convex parts of many faces; at random points within the radius of a centre
    the faces kept give the very signed distances all of them give, and far fewer are kept."""
    from scipy.spatial import ConvexHull

    from sb3_synagent.retarget.palms import nearby_planes, signed_distance

    rng = np.random.default_rng(3)
    parts = [ConvexHull(rng.normal(size=(400, 3)) * 0.3 + off).equations for off in (0.0, 0.5)]
    for centre in (np.array([0.35, 0.0, 0.0]), np.array([0.0, 0.0, 0.9]), np.zeros(3)):
        near = nearby_planes(parts, centre, 0.15)
        direction = rng.normal(size=(2000, 3))
        pts = centre + direction / np.linalg.norm(direction, axis=1, keepdims=True) * (
            0.15 * rng.uniform(size=(2000, 1)) ** (1 / 3)
        )
        np.testing.assert_array_equal(signed_distance(pts, near), signed_distance(pts, parts))
        assert sum(len(p) for p in near) < 0.5 * sum(len(p) for p in parts)
