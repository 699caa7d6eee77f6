import mujoco
import numpy as np
import pytest

from sb3_synagent.body import HumanoidConfig, Skeleton, humanoid_model_xml
from sb3_synagent.body.humanoid import standing_height
from sb3_synagent.body.skeleton import (
    BODY_NAMES,
    BODY_NAMES_NO_HANDS,
    joint_names,
    joint_range_deg,
    mirror_name,
)

VARIANTS = [
    ("none", None),
    ("full", None),
    ("none", (2.5, 1, 0, 0, 0.5, 0, -0.5, 0, 1, 0)),
    ("full", (-2.5, -0.5, 0, -0.5, 1, 1, 1, -0.5, -1, 0.5)),
]


def _model(hands, shape=None):
    return mujoco.MjModel.from_xml_string(humanoid_model_xml(HumanoidConfig(hands, shape)))


def test_topology_and_names():
    assert len(BODY_NAMES) == 52 and len(set(BODY_NAMES)) == 52
    assert len(BODY_NAMES_NO_HANDS) == 22
    for hands, nb, nu in (("full", 52, 153), ("none", 22, 63)):
        m = _model(hands)
        assert m.nbody - 1 == nb and m.nu == nu
        names = [m.actuator(i).name for i in range(m.nu)]
        assert names == list(joint_names(hands))


def test_right_ranges_mirror_left():
    for name in BODY_NAMES[1:]:
        if name.startswith("L_"):
            left, right = joint_range_deg(name), joint_range_deg(mirror_name(name))
            np.testing.assert_array_equal(right[0], -left[0][::-1])
            np.testing.assert_array_equal(right[1], left[1])


@pytest.mark.parametrize("hands,shape", VARIANTS)
def test_masses_from_geometry_are_human(hands, shape):
    m = _model(hands, shape)
    assert 40.0 < m.body_mass.sum() < 100.0
    assert np.all(m.body_mass[1:] > 0)


@pytest.mark.parametrize("hands,shape", VARIANTS)
def test_uniformly_random_targets_never_destabilise(hands, shape):
    """3,000 control steps at 30 Hz of uniformly random PD targets (at the release's
    physics step: 1/60 s, 2 substeps)."""
    m = _model(hands, shape)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange.T
    for _ in range(3000):
        d.ctrl[:] = rng.uniform(lo, hi)
        for _ in range(round(1.0 / (30.0 * m.opt.timestep))):
            mujoco.mj_step(m, d)
        assert np.all(np.isfinite(d.qacc))
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0
    assert np.abs(d.qvel).max() < 200.0


@pytest.mark.parametrize("hands", ["none", "full"])
def test_stands_ten_seconds_under_standing_targets(hands):
    m = _model(hands)
    d = mujoco.MjData(m)
    for _ in range(round(10.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    skel = Skeleton.from_shape(None, hands)
    assert abs(d.qpos[2] - standing_height(skel)) < 0.03


def test_set_armature_sets_each_hinge_by_its_gain_group():
    from sb3_synagent.body.humanoid import set_armature

    m = _model("full")
    hinges = m.jnt_dofadr[m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE]
    assert np.all(m.dof_armature[hinges] == 0.05)
    groups = {"leg": 1.0, "toe": 2.0, "spine": 3.0, "arm": 4.0, "wrist": 5.0, "finger": 6.0}
    set_armature(m, groups)
    # 6 leg + 2 toe + 3 spine + 8 arm/neck/head + 2 wrist + 30 finger bodies, 3 hinges each
    values, counts = np.unique(m.dof_armature[hinges], return_counts=True)
    assert dict(zip(values.tolist(), counts.tolist())) == {
        1.0: 18,
        2.0: 6,
        3.0: 9,
        4.0: 24,
        5.0: 6,
        6.0: 90,
    }
