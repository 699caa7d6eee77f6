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


def test_level_toes_lifts_a_sinking_toe_box_and_moves_no_joint():
    """The foot pitched toe-down with the toe joint 3 cm above the floor: the toe box's front
    corners are under it; leveling the toe's pitch clears them and every joint stays put."""
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.retarget.soles import level_toes

    skel = Skeleton.from_shape(None, "none")
    angles = np.zeros((2, len(skel.names) - 1, 3))
    ankle = skel.names.index("L_Ankle") - 1
    angles[:, ankle, 1] = np.deg2rad(30.0)  # toe down
    root_quat = np.tile([1.0, 0.0, 0.0, 0.0], (2, 1))
    pos, _ = skel.forward_angles(np.zeros((2, 3)), root_quat, angles)
    toe = skel.names.index("L_Toe")
    root = np.array([[0.0, 0.0, 0.03 - pos[0, toe, 2]]] * 2)  # toe joint 3 cm up
    low = lambda a: _lowest(skel, root, root_quat, a, "L_Toe")  # noqa: E731
    assert low(angles) < -0.005
    fixed = level_toes(skel, root, root_quat, angles)
    assert low(fixed) >= 0.0
    before, _ = skel.forward_angles(root, root_quat, angles)
    after, _ = skel.forward_angles(root, root_quat, fixed)
    np.testing.assert_array_equal(before, after)  # joints untouched
    changed = np.flatnonzero(np.abs(fixed - angles).sum(axis=(0, 2)))
    assert list(changed) == [toe - 1]


def _lowest(skel, root, root_quat, angles, body):
    from sb3_synagent.body.geoms import sole_corners

    pos, rot = skel.forward_angles(root, root_quat, angles)
    k = skel.names.index(body)
    corners = sole_corners(skel.shape)[body]
    return float((pos[:, k, None, 2] + np.einsum("tij,cj->tci", rot[:, k], corners)[..., 2]).min())


def test_when_every_clip_fails_nothing_is_written_and_the_summary_says_so(
    agent_dataset, tmp_path, monkeypatch, capsys
):
    from sb3_synagent.cli.main import main
    from sb3_synagent.retarget import batch
    from sb3_synagent.retarget.report import format_summary

    assert format_summary({}) == "no clip was retargeted: nothing to report"
    monkeypatch.setattr(batch, "retarget_one", lambda *a: (None, [], "solver failed"))
    out = tmp_path / "rt"
    assert main(["retarget", str(agent_dataset.root), "--out", str(out)]) == 2
    assert "no clip could be retargeted" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.iterdir())


def test_contact_frame_counts_wrists_over_every_agent_and_takes_the_middle_tie():
    """Two people over five frames, wrist contacts (+1) at: A's first wrist frames 1-2, B's
    first wrist frames 2-3 and second wrist frame 3 (a -1 label at frame 0 is no contact):
    counts 0, 1, 2, 2, 0 over both people; the tie at frames 2 and 3 gives its middle, 3."""
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.body.skeleton import HAND_BODIES
    from sb3_synagent.motion.clip import AgentMotion, Clip
    from sb3_synagent.retarget.figure import contact_frame

    skel = Skeleton.from_shape(None, "none")
    n, t = len(skel.names), 5
    first, second = (skel.names.index(h) for h in HAND_BODIES[:2])
    contact_a = np.zeros((t, n), np.int8)
    contact_a[[1, 2], first] = 1
    contact_a[0, first] = -1
    contact_b = np.zeros((t, n), np.int8)
    contact_b[[2, 3], first] = 1
    contact_b[3, second] = 1
    pos = np.zeros((t, n, 3))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (t, n, 1))
    agents = [
        AgentMotion(skel.names, pos, quat, c, skeleton="synagent", shape=np.zeros(10))
        for c in (contact_a, contact_b)
    ]
    clip = Clip("c", 30.0, agents, "box", np.zeros((t, 3)), np.tile([1.0, 0, 0, 0], (t, 1)))
    assert contact_frame(clip) == 3
