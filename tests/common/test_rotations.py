import numpy as np
import pytest

from sb3_synagent.common import rotations as r


def test_quarter_turn_about_z_takes_x_to_y():
    q = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    np.testing.assert_allclose(r.quat_rotate(q, [1.0, 0, 0]), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(r.quat_to_matrix(q) @ [1.0, 0, 0], [0, 1, 0], atol=1e-12)


def test_product_applies_right_factor_first():
    qz = r.axis_angle_to_quat(np.array([0, 0, np.pi / 2]))
    qx = r.axis_angle_to_quat(np.array([np.pi / 2, 0, 0]))
    # x-turn takes y to z; the z-turn then leaves z alone
    np.testing.assert_allclose(
        r.quat_rotate(r.quat_mul(qz, qx), [0, 1.0, 0]), [0, 0, 1], atol=1e-12
    )


def test_xyzw_reorders():
    q = np.array([0.1, 0.2, 0.3, 0.9])
    np.testing.assert_array_equal(r.quat_from_xyzw(q), [0.9, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(r.quat_to_xyzw(r.quat_from_xyzw(q)), q)


@pytest.mark.parametrize("seed", range(3))
def test_matrix_quat_round_trip(seed):
    rng = np.random.default_rng(seed)
    q = r.quat_normalize(rng.normal(size=(50, 4)))
    q = np.where(q[:, :1] < 0, -q, q)
    np.testing.assert_allclose(r.matrix_to_quat(r.quat_to_matrix(q)), q, atol=1e-9)


def test_euler_xyz_is_intrinsic_hinge_order_and_inverts():
    a = np.array([0.3, -0.5, 1.1])
    m = r.euler_xyz_to_matrix(a)
    np.testing.assert_allclose(m, r.rot_x(0.3) @ r.rot_y(-0.5) @ r.rot_z(1.1), atol=1e-12)
    np.testing.assert_allclose(r.matrix_to_euler_xyz(m), a, atol=1e-12)


def test_axis_angle_matrix_matches_quaternion():
    aa = np.array([0.4, -0.2, 0.7])
    np.testing.assert_allclose(
        r.axis_angle_to_matrix(aa), r.quat_to_matrix(r.axis_angle_to_quat(aa)), atol=1e-12
    )
    np.testing.assert_allclose(r.axis_angle_to_matrix(np.zeros(3)), np.eye(3))
