"""Laying the closed hands on the object (retarget/palms.py) against hand-worked poses."""

from types import SimpleNamespace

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


def _two_geoms(part_xml: str) -> tuple:
    """A MuJoCo model of a free closed-hand box (the agent's) and ``part_xml`` at the origin."""
    import mujoco

    from sb3_synagent.body.geoms import hand_box

    half, _ = hand_box(None)
    xml = f"""<mujoco><asset>{part_xml[0]}</asset><worldbody>{part_xml[1]}
      <body name="hand"><freejoint/><geom name="hand" type="box" size="{" ".join(map(str, half))}"/>
      </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model), half


def _random_poses(rng, n: int, half: np.ndarray, out=(-0.02, 0.12)) -> tuple:
    """Random rotations at centres near the surface of a box of ``half`` sizes: off a face's
    plane by ``out`` (metres, outward), anywhere over the face and 5 cm beyond its edges."""
    from scipy.spatial.transform import Rotation

    centres = rng.uniform(-half - 0.05, half + 0.05, (n, 3))
    face = rng.integers(0, 3, n)
    sign = rng.choice([-1.0, 1.0], n)
    centres[np.arange(n), face] = sign * (half[face] + rng.uniform(*out, n))
    return centres, Rotation.random(n, random_state=rng).as_matrix()


def _mujoco_depth(model, data, centre: np.ndarray, rot: np.ndarray) -> float:
    import mujoco

    data.qpos[:3], data.qpos[3:7] = centre, 0.0
    mujoco.mju_mat2Quat(data.qpos[3:7], rot.reshape(-1))
    mujoco.mj_kinematics(model, data)
    return -mujoco.mj_geomDistance(model, data, 1, 0, 0.5, None)


def test_a_hand_box_s_depth_in_a_box_is_the_one_mujoco_s_contact_reports():
    """The separating-axis depth of the agent's hand box in the large box, at 300 random poses
    around its surface (edges and corners straddled too), against MuJoCo's own box-box
    distance on the same two geoms."""
    from sb3_synagent.objects.catalogue import make_object
    from sb3_synagent.retarget.palms import convex_solids, solid_overlap

    half_box = np.array([0.3, 0.225, 0.21])  # box_large
    (solid,) = convex_solids(make_object("box_large"))
    model, data, half = _two_geoms(
        ("", f'<geom type="box" size="{" ".join(map(str, half_box))}"/>')
    )
    centres, rots = _random_poses(np.random.default_rng(0), 300, half_box)
    ours = solid_overlap(centres, np.swapaxes(rots, 1, 2), half, solid)
    theirs = np.array([_mujoco_depth(model, data, c, r) for c, r in zip(centres, rots)])
    inside = theirs > 0
    assert 60 < inside.sum() < 290  # both touching and apart among the poses
    np.testing.assert_allclose(ours[inside], theirs[inside], atol=1e-6)
    assert (ours[~inside] == 0).all()


def test_on_a_convex_mesh_the_depth_is_never_less_than_mujoco_s():
    """A convex mesh of many faces (a rounded blob): the depth skips near-flat edges' axes, so
    it may exceed the true one, never fall short of it; on most poses it is within 2 mm."""
    import trimesh

    from sb3_synagent.objects.asset import ConvexPart
    from sb3_synagent.retarget.palms import convex_solids, solid_overlap

    blob = trimesh.creation.icosphere(subdivisions=2, radius=0.2)
    blob.apply_scale([1.2, 1.0, 0.8])
    part = ConvexPart("mesh", vertices=np.asarray(blob.vertices))
    (solid,) = convex_solids(SimpleNamespace(parts=[part]))
    vertex = " ".join(f"{x:.9f}" for x in np.asarray(blob.vertices).reshape(-1))
    model, data, half = _two_geoms(
        (f'<mesh name="blob" vertex="{vertex}"/>', '<geom type="mesh" mesh="blob"/>')
    )
    centres, rots = _random_poses(
        np.random.default_rng(1), 200, np.array([0.24, 0.2, 0.16]), (-0.06, 0.06)
    )
    ours = solid_overlap(centres, np.swapaxes(rots, 1, 2), half, solid)
    theirs = np.array([_mujoco_depth(model, data, c, r) for c, r in zip(centres, rots)])
    inside = theirs > 0.002
    assert inside.sum() > 40
    assert (ours[inside] >= theirs[inside] - 1e-4).all()
    assert np.median(ours[inside] - theirs[inside]) < 0.002


def _pierced(grip_depth: float):
    """A T-posed agent whose left fingers point 30 degrees down into the large box, whose top
    face is where the palm of a level hand lies; the hand labelled touching. Returns the
    angles before and after place_palms, the palm points' signed distances of both, ..."""
    from sb3_synagent.body.geoms import hand_box_points
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.objects.catalogue import make_object
    from sb3_synagent.retarget.palms import (
        convex_solids,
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
    planes, solids = part_planes(asset), convex_solids(asset)
    touching = np.ones((3, 2), bool)
    fixed = place_palms(
        skel, root, root_quat, angles, touching, object_pos, object_rot, planes, solids, grip_depth
    )

    def palm_sd(a):
        _, rot = skel.forward_angles(root, root_quat, a)
        world = pos[:, k, None] + np.einsum("tij,pj->tpi", rot[:, k], points)
        return signed_distance(world - centre, planes)

    def overlap(a):  # what the retargeting report reads, (T, 2)
        p, rot = skel.forward_angles(root, root_quat, a)
        return hand_overlap(
            skel.names, skel.parents, p, rot, skel.shape, object_pos, object_rot, planes, solids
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
        [],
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
    from sb3_synagent.retarget.palms import convex_solids, hand_overlap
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
    planes, solids = part_planes(asset), convex_solids(asset)

    def run(grip):
        config = RetargetConfig(hands="none", grip_depth=grip)
        res = retarget_clip(
            clip, asset.surface_points, None, config, object_planes=planes, object_solids=solids
        )
        return res.clip

    def overlap(c):
        return np.concatenate([
            hand_overlap(a.body_names, parent_indices(tuple(a.body_names)), a.body_pos,
                         quat_to_matrix(a.body_quat), a.shape, c.object_pos,
                         quat_to_matrix(c.object_quat), planes, solids)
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
