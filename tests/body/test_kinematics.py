import mujoco
import numpy as np
import pytest

from sb3_synagent.body import HumanoidConfig, Skeleton, humanoid_model_xml
from sb3_synagent.body.shape import SHAPE_STEP, offsets_for_shape, template_offsets
from sb3_synagent.body.skeleton import BODY_NAMES
from sb3_synagent.common.rotations import axis_angle_to_quat, matrix_to_quat


@pytest.mark.parametrize("hands", ["none", "full"])
def test_numpy_fk_matches_mujoco(hands):
    shape = np.array([1.0, -1, 0.5, 2, 0, 0, 0, 1, 0, 0])
    m = mujoco.MjModel.from_xml_string(humanoid_model_xml(HumanoidConfig(hands, tuple(shape))))
    d = mujoco.MjData(m)
    skel = Skeleton.from_shape(shape, hands)
    rng = np.random.default_rng(1)
    angles = rng.uniform(-0.6, 0.6, size=(1, skel.n_bodies - 1, 3))
    root_q = axis_angle_to_quat(np.array([0.2, -0.1, 1.0]))
    root_p = np.array([0.3, -0.2, 1.1])
    d.qpos[:3], d.qpos[3:7], d.qpos[7:] = root_p, root_q, angles.reshape(-1)
    mujoco.mj_kinematics(m, d)
    pos, rot = skel.forward_angles(root_p[None], root_q[None], angles)
    np.testing.assert_allclose(pos[0], d.xpos[1:], atol=1e-6)
    ours, theirs = matrix_to_quat(rot[0]), d.xquat[1:]
    np.testing.assert_allclose(
        ours * np.sign(ours[:, :1]), theirs * np.sign(theirs[:, :1]), atol=1e-6
    )


def test_shape_components_scale_their_segments():
    base = template_offsets()
    knee = BODY_NAMES.index("L_Knee")
    elbow = BODY_NAMES.index("L_Elbow")
    leg = offsets_for_shape(np.eye(10)[1])
    np.testing.assert_allclose(leg[knee, 2], base[knee, 2] * (1 + SHAPE_STEP))
    np.testing.assert_allclose(leg[elbow], base[elbow])
    tall = offsets_for_shape(np.eye(10)[0] * 2)
    np.testing.assert_allclose(tall[elbow], base[elbow] * (1 + 2 * SHAPE_STEP))


def test_bad_shape_vectors_are_rejected():
    with pytest.raises(ValueError, match="10 entries"):
        offsets_for_shape(np.zeros(9))
    with pytest.raises(ValueError, match="range"):
        offsets_for_shape(np.full(10, np.nan))


def test_hinge_angles_pick_the_decomposition_inside_the_joint_range():
    from sb3_synagent.body.kinematics import hinge_angles
    from sb3_synagent.common.rotations import rot_y

    knee = rot_y(np.deg2rad(100.0))[None, None]  # bent past 90 degrees
    np.testing.assert_allclose(
        np.degrees(hinge_angles(knee, ("L_Knee",))[0, 0]), [0, 100, 0], atol=1e-9
    )


def test_hinge_angles_stay_continuous_through_gimbal_lock():
    from sb3_synagent.body.kinematics import hinge_angles
    from sb3_synagent.common.rotations import euler_xyz_to_matrix, rot_y, rot_z

    flex = np.deg2rad(np.linspace(-60, -120, 61))  # hip flexing through -90 degrees
    local = (rot_y(flex) @ rot_z(np.deg2rad(12.0)))[:, None]  # with a little thigh twist
    ang = hinge_angles(local, ("L_Hip",))[:, 0]
    assert np.abs(np.diff(ang, axis=0)).max() < np.deg2rad(15)
    rel = np.swapaxes(euler_xyz_to_matrix(ang), -1, -2) @ local[:, 0]
    err = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))
    assert err.max() < 3.0 and err[0] < 1e-6 and err[-1] < 0.5
