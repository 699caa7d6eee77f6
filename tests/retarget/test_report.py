"""The retargeting report's figures against hand-worked poses."""

import numpy as np
import pytest


def test_sole_penetration_reads_the_agents_foot_boxes():
    """A T-pose standing on the floor has its soles at z = 0; lowered by 1 cm they are 10 mm
    under it while every joint is still well above it (what a joint-only check missed)."""
    from sb3_synagent.body.humanoid import standing_height
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.motion.clip import AgentMotion
    from sb3_synagent.retarget.report import sole_lowest

    skel = Skeleton.from_shape(None, "none")
    pos = skel.tpose_positions() + np.array([0.0, 0.0, standing_height(skel)])
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (len(skel.names), 1))
    for drop, lowest in ((0.0, 0.0), (0.01, -0.01)):
        motion = pos[None] - [0.0, 0.0, drop]
        agent = AgentMotion(
            skel.names,
            motion,
            quat[None],
            np.zeros((1, len(skel.names)), np.int8),
            skeleton="synagent",
            shape=np.zeros(10),
        )
        assert sole_lowest(agent) == pytest.approx(lowest, abs=1e-9)
        assert motion[0, :, 2].min() > 0.0  # the joints alone show nothing
