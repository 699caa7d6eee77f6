"""Hand-worked truth for every reward factor, termination rule and observation frame."""

import numpy as np
import pytest

from sb3_synagent.common.rotations import axis_angle_to_quat
from sb3_synagent.envs.terms import observations as ob
from sb3_synagent.envs.terms import rewards as rw
from sb3_synagent.envs.terms import terminations as tm

W = rw.RewardWeights()


def test_imitation_factor_is_exp_of_weighted_deviations():
    dev = {"body_pos": np.array([0.01, 0.0]), "object_rot": np.array([0.0, 0.5])}
    f = rw.imitation_factor(dev, W)
    np.testing.assert_allclose(f, [np.exp(-20 * 0.01), np.exp(-2 * 0.5)])


def _state(n=1, b=2):
    z = np.zeros((n, b, 3))
    q = np.zeros((n, b, 4))
    q[..., 0] = 1
    return {
        "body_pos": z.copy(),
        "body_linvel": z.copy(),
        "body_angvel": z.copy(),
        "ig": z.copy(),
        "body_quat": q,
        "object_pos": np.zeros(3),
        "object_linvel": np.zeros(3),
        "object_angvel": np.zeros(3),
        "object_quat": np.array([1.0, 0, 0, 0]),
    }


def test_deviations_hand_worked():
    sim, ref = _state(), _state()
    ref["body_pos"][0, 0, 0] = 0.1  # body 0 is 10 cm off ...
    ref["ig"][0, 1, 0] = 1.0  # ... and touches the object; body 1 is 1 m from it
    sim["body_quat"][0, 1] = axis_angle_to_quat(np.array([0.0, 0.0, 0.3]))
    sim["body_linvel"][0, 1] = [0.0, 2.0, 0.0]
    sim["object_pos"] = np.array([0.0, 0.0, 0.2])
    sim["object_quat"] = axis_angle_to_quat(np.array([0.5, 0.0, 0.0]))
    d = rw.imitation_deviations(sim, ref, 5.0)
    w0 = 0.25 + 0.5 * 1 / (1 + np.exp(-5))  # the body at the object weighs most
    assert d["body_pos"][0] == pytest.approx(w0 * 0.01)
    assert d["body_rot"][0] == pytest.approx(0.3**2 / 2)
    assert d["body_vel"][0] == pytest.approx(4.0 / 2)
    assert d["body_angvel"][0] == 0.0 and d["ig"][0] == pytest.approx(0.5)
    assert d["object_pos"][0] == pytest.approx(0.04)
    assert d["object_rot"][0] == pytest.approx(0.25)
    ref["ig"][0, 1, 0], ref["ig"][0, 0, 0] = 0.0, 1.0  # now body 0 is the far one
    w0_far = 0.25 + 0.5 * np.exp(-5) / (1 + np.exp(-5))
    assert rw.imitation_deviations(sim, ref, 5.0)["body_pos"][0] == pytest.approx(w0_far * 0.01)


def test_contact_factor_counts_only_labelled_bodies():
    labels = np.array([[1, 1, 0, -1, -1]])
    contact = np.array([[1.0, 0.0, 1.0, 1.0, 0.0]])  # one +1 missed, one -1 touching
    f = rw.contact_factor(labels, contact, 2.0)
    assert f[0] == pytest.approx(np.exp(-2.0 * 2 / 4))
    assert rw.contact_factor(labels, np.array([[1.0, 1, 0, 0, 0]]), 2.0)[0] == 1.0


def test_energy_factor():
    qdot = np.array([[1.0, -3.0]])
    f = np.array([[10.0, 500.0]])
    assert rw.energy_factor(qdot, f, W)[0] == pytest.approx(np.exp(-0.002 * 2 - 1e-4 * 500))


def test_trajectory_factor():
    f = rw.trajectory_factor(np.array([1.0, 0, 0]), np.array([1.0, 0.3, 0.4]), 5.0, 3)
    np.testing.assert_allclose(f, np.exp(-5 * 0.5))


def test_quat_angle():
    q = axis_angle_to_quat(np.array([0.0, 0.0, 0.7]))
    assert rw.quat_angle(q, np.array([1.0, 0, 0, 0])) == pytest.approx(0.7)
    assert rw.quat_angle(-q, q) == pytest.approx(0.0, abs=1e-7)


def test_body_error_rule():
    ref = np.zeros((2, 3, 3))
    pos = ref.copy()
    pos[1, :, 2] = 0.6
    np.testing.assert_array_equal(tm.body_error_exceeded(pos, ref, 0.5), [False, True])


def test_object_error_and_root_height_rules():
    assert tm.object_error_exceeded(np.zeros(3), np.array([0.3, 0.4, 0.0]), 0.5, 2).tolist() == [
        False,
        False,
    ]
    assert tm.object_error_exceeded(np.zeros(3), np.array([0.3, 0.5, 0.0]), 0.5, 2).all()
    roots = np.array([[0, 0, 0.9], [0, 0, 0.25]])
    np.testing.assert_array_equal(tm.root_too_low(roots, 0.3), [False, True])


def test_hand_mismatch_needs_more_than_the_limit_consecutive_frames():
    labels = np.array([[1, 1]])
    counter = np.zeros(1, int)
    for _ in range(10):
        fired, counter = tm.hand_mismatch(labels, np.array([[1.0, 0.0]]), counter, 10)
        assert not fired[0]
    fired, counter = tm.hand_mismatch(labels, np.array([[1.0, 0.0]]), counter, 10)
    assert fired[0] and counter[0] == 11
    fired, counter = tm.hand_mismatch(labels, np.array([[1.0, 1.0]]), counter, 10)
    assert not fired[0] and counter[0] == 0  # contact regained resets the count


def test_heading_frame_puts_the_agent_at_origin_facing_x():
    q = axis_angle_to_quat(np.array([0.0, 0.0, np.pi / 2]))  # facing +y
    pos = np.array([[[1.0, 2.0, 0.9], [1.0, 3.0, 0.9]]])  # a body 1 m in front
    ctx = ob.ObsContext(
        pos,
        np.tile(q, (1, 2, 1)),
        np.zeros((1, 2, 3)),
        np.zeros((1, 2, 3)),
        np.zeros((1, 2)),
        np.array([1.0, 2.0, 0.5]),
        np.array([1.0, 0, 0, 0]),
        np.zeros(3),
        np.zeros(3),
        np.zeros((1, 2, 3)),
    )
    np.testing.assert_allclose(
        ob.compose(ctx, ("body_pos",), np.float64).reshape(2, 3),
        [[0, 0, 0.9], [1, 0, 0.9]],
        atol=1e-12,
    )
    rot = ob.compose(ctx, ("body_rot",), np.float64).reshape(2, 6)
    np.testing.assert_allclose(rot[0], [1, 0, 0, 0, 1, 0], atol=1e-12)  # identity in its frame


def test_ig_encoding_decays_with_distance():
    n = np.array([1.0, 0, 0, 0])
    ig = np.array([[[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]]])
    ctx = ob.ObsContext(
        np.zeros((1, 2, 3)),
        np.tile(n, (1, 2, 1)),
        np.zeros((1, 2, 3)),
        np.zeros((1, 2, 3)),
        np.zeros((1, 2)),
        np.zeros(3),
        n,
        np.zeros(3),
        np.zeros(3),
        ig,
    )
    enc = ob.compose(ctx, ("ig",), np.float64).reshape(2, 3)
    np.testing.assert_allclose(enc[1], [np.exp(-1.0), 0, 0])  # v/|v| exp(-5 |v|)
    np.testing.assert_allclose(enc[0], 0.0)


def _random_state(rng, n=2, b=5):
    q = rng.normal(size=(n, b, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    oq = rng.normal(size=4)
    return {
        "body_pos": rng.normal(size=(n, b, 3)),
        "body_linvel": rng.normal(size=(n, b, 3)),
        "body_angvel": rng.normal(size=(n, b, 3)),
        "ig": rng.normal(size=(n, b, 3)) * 0.3,
        "body_quat": q,
        "object_pos": rng.normal(size=3),
        "object_linvel": rng.normal(size=3),
        "object_angvel": rng.normal(size=3),
        "object_quat": oq / np.linalg.norm(oq),
    }


def test_compiled_reward_equals_the_product_of_its_factors():
    from sb3_synagent.envs.terms import kernels

    rng = np.random.default_rng(0)
    sim, ref = _random_state(rng), _random_state(rng)
    labels = rng.integers(-1, 2, size=(2, 5)).astype(np.int8)
    contact = rng.integers(0, 2, size=(2, 5)).astype(float)
    qdot, forces = rng.normal(size=(2, 12)), rng.uniform(0, 300, size=(2, 5))
    lam = np.array([W.deviation[k] for k in rw.DEVIATION_NAMES])
    keys = ("body_pos", "body_quat", "body_linvel", "body_angvel", "ig")
    okeys = ("object_pos", "object_quat", "object_linvel", "object_angvel")
    args = [a for k in keys for a in (sim[k], ref[k])] + [
        a for k in okeys for a in (sim[k], ref[k])
    ]
    # the kernel's order: (sim, ref) pairs of the body arrays, then of the object's
    table = kernels.imitation_reward(
        *args, labels, contact, qdot, forces, lam, W.near_object, W.contact, W.joint_vel, W.force
    )
    dev = rw.imitation_deviations(sim, ref, W.near_object)
    np.testing.assert_allclose(table[:, 0], rw.imitation_factor(dev, W))
    np.testing.assert_allclose(table[:, 1], rw.contact_factor(labels, contact, W.contact))
    np.testing.assert_allclose(table[:, 2], rw.energy_factor(qdot, forces, W))
    np.testing.assert_allclose(table[:, 3:], np.stack([dev[k] for k in rw.DEVIATION_NAMES], 1))


@pytest.mark.parametrize("case", ["none", "root", "object", "body", "hand"])
def test_compiled_termination_agrees_with_each_rule(case):
    from sb3_synagent.envs.terms import kernels

    th = tm.TerminationThresholds()
    ref = np.zeros((2, 3, 3))
    pos = ref.copy()
    pos[:, 0, 2] = 0.9
    ref[:, 0, 2] = 0.9
    obj, robj = np.zeros(3), np.zeros(3)
    labels = np.ones((2, 2), np.int8)
    touch = np.ones((2, 2))
    counter = np.zeros(2, np.int64)
    if case == "root":
        pos[1, 0, 2] = ref[1, 0, 2] = 0.2
    elif case == "object":
        obj[0] = 0.6
    elif case == "body":
        pos[0] += 0.7
    elif case == "hand":
        touch[1, 0] = 0.0
        counter[1] = th.hand_mismatch_frames
    code = kernels.first_termination(
        pos[:, 0, 2],
        th.root_height,
        obj,
        robj,
        th.object_error,
        pos,
        ref,
        th.body_error,
        labels,
        touch,
        counter,
        th.hand_mismatch_frames,
        True,
    )
    want = {"none": 0, "root": 1, "object": 2, "body": 3, "hand": 4}[case]
    assert code == want
    assert tm.root_too_low(pos[:, 0], th.root_height).any() == (case == "root")
    assert tm.object_error_exceeded(obj, robj, th.object_error, 2).any() == (case == "object")
    assert tm.body_error_exceeded(pos, ref, th.body_error).any() == (case == "body")
