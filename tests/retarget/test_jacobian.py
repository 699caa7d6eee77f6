"""The solver's analytic joint Jacobian against automatic differentiation of the bridge body."""

import numpy as np
import pytest
import torch

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.common.rotations import axis_angle_to_matrix
from sb3_synagent.retarget.bridge import DTYPE, BridgeBody, axis_angle
from sb3_synagent.retarget.jacobian import FrameKinematics


@pytest.mark.parametrize("hands", ["none", "full"])
def test_analytic_jacobian_equals_autograd_through_the_bridge(hands):
    rng = np.random.default_rng(0)
    beta = rng.uniform(-1, 1, 10)
    skel = Skeleton.from_shape(beta, hands)
    kin = FrameKinematics(skel)
    root = rng.normal(size=3)
    rot = axis_angle_to_matrix(rng.normal(size=3))
    angles = rng.uniform(-1, 1, (skel.n_bodies - 1, 3))
    pos, axes = kin.positions(root, rot, angles)
    jac = kin.jacobian(pos, axes)

    body = BridgeBody(skel.names)
    b = torch.tensor(beta)
    r0 = torch.tensor(rot)

    def fk(x):
        rp, dr, an = x[:3], x[3:6], x[6:].reshape(-1, 3)
        return body.forward_angles(rp[None], (axis_angle(dr) @ r0)[None], an[None], b)[0][0]

    x0 = torch.cat(
        [torch.tensor(root), torch.zeros(3, dtype=DTYPE), torch.tensor(angles.reshape(-1))]
    )
    np.testing.assert_allclose(fk(x0).numpy(), pos, atol=1e-12)
    auto = torch.autograd.functional.jacobian(fk, x0).numpy()  # (B, 3, V)
    np.testing.assert_allclose(jac, auto, atol=1e-9)
