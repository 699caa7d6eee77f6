"""The bridge body against the numpy skeleton, and shape fits with known answers."""

import numpy as np
import pytest
import torch

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.skeleton import body_names
from sb3_synagent.common.rotations import axis_angle_to_matrix, euler_xyz_to_matrix
from sb3_synagent.retarget.bridge import DTYPE, BridgeBody, axis_angle, euler_xyz
from sb3_synagent.retarget.shape_fit import fit_motion_shape, fit_shape, humanoid_tpose, mjcf_tpose
from tests.conftest import REF_HUMANOID, need_shared


@pytest.mark.parametrize("hands", ["none", "full"])
def test_bridge_fk_equals_the_skeleton_fk(hands):
    rng = np.random.default_rng(0)
    beta = rng.uniform(-2, 2, 10)
    skel = Skeleton.from_shape(beta, hands)
    t = 5
    root = rng.normal(size=(t, 3))
    rq = rng.normal(size=(t, 4))
    rq /= np.linalg.norm(rq, axis=1, keepdims=True)
    ang = rng.uniform(-1, 1, (t, skel.n_bodies - 1, 3))
    pos, rot = skel.forward_angles(root, rq, ang)
    body = BridgeBody(skel.names)
    from sb3_synagent.common.rotations import quat_to_matrix

    bp, br = body.forward_angles(
        torch.tensor(root), torch.tensor(quat_to_matrix(rq)), torch.tensor(ang), torch.tensor(beta)
    )
    np.testing.assert_allclose(bp.numpy(), pos, atol=1e-12)
    np.testing.assert_allclose(br.numpy(), rot, atol=1e-12)


def test_rotation_helpers_match_numpy_and_have_gradients():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(4, 3))
    np.testing.assert_allclose(
        euler_xyz(torch.tensor(a)).numpy(), euler_xyz_to_matrix(a), atol=1e-12
    )
    np.testing.assert_allclose(
        axis_angle(torch.tensor(a)).numpy(), axis_angle_to_matrix(a), atol=1e-12
    )
    v = torch.zeros(1, 3, dtype=DTYPE, requires_grad=True)
    assert torch.autograd.gradcheck(lambda x: axis_angle(x), (v + 1e-3,))
    body = BridgeBody(body_names("none"))
    ang = torch.tensor(rng.uniform(-1, 1, (2, 21, 3)), requires_grad=True)
    root = torch.zeros(2, 3, dtype=DTYPE)
    eye = torch.eye(3, dtype=DTYPE).expand(2, 3, 3)
    assert torch.autograd.gradcheck(lambda x: body.forward_angles(root, eye, x)[0], (ang,))


def test_fit_recovers_our_own_humanoids_shape_exactly():
    beta = np.array([1.0, -0.5, 0.8, 1.2, -1.0, 0.5, 0.0, 0.7, -0.4, 0.3])
    names, tpose = humanoid_tpose(beta, "full")
    fit = fit_shape(names, tpose, align=False)
    assert fit.mean_residual < 1e-5
    # girth changes no joint position, so only the other nine are determined
    np.testing.assert_allclose(np.delete(fit.beta, 6), np.delete(beta, 6), atol=1e-4)


def test_shape_fit_to_an_independently_made_skeleton():
    xml = need_shared(REF_HUMANOID)
    names, tpose = mjcf_tpose(xml, body_names("none"))
    fit = fit_shape(names, tpose)
    assert fit.mean_residual < 0.01, fit.table()  # under 1 cm for the 22 body joints
    plain = fit_shape(names, tpose, align=False)
    assert plain.mean_residual > fit.mean_residual  # shape alone cannot match its posture


def test_motion_fit_finds_the_subject_shape_from_posed_joints():
    rng = np.random.default_rng(2)
    beta = rng.uniform(-1.5, 1.5, 10)
    beta[6] = 0.0
    skel = Skeleton.from_shape(beta, "none")
    t = 20
    ang = rng.uniform(-0.6, 0.6, (t, 21, 3))
    q = np.tile([1.0, 0, 0, 0], (t, 1))
    pos, rot = skel.forward_angles(rng.normal(size=(t, 3)), q, ang)
    fit = fit_motion_shape(skel.names, pos, rot, align=False)
    assert fit.mean_residual < 1e-5
    # girth and hand size (no fingers here) move none of these joints
    np.testing.assert_allclose(np.delete(fit.beta, [6, 7]), np.delete(beta, [6, 7]), atol=1e-3)


def test_mjcf_without_our_bodies_is_refused(tmp_path):
    xml = tmp_path / "robot.xml"
    xml.write_text(
        "<mujoco><worldbody><body name='base'><geom size='0.1'/></body></worldbody></mujoco>"
    )
    with pytest.raises(ValueError, match="robot.xml: body 'Pelvis' not found"):
        mjcf_tpose(xml)
