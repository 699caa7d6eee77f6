"""Frozen policies and the teacher bank's routing."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy

from sb3_synagent.policies import CentralValuePolicy
from sb3_synagent.policies.frozen import ObsNormalizer, PolicyActor
from sb3_synagent.policies.teachers import TeacherBank

ACT = spaces.Box(-1, 1, (3,), np.float32)


def constant_policy(value: float, obs_space=None, act_space=ACT) -> ActorCriticPolicy:
    """A policy whose mean action is ``value`` on every dimension, whatever it observes."""
    obs_space = obs_space or spaces.Box(-np.inf, np.inf, (4,), np.float32)
    cls = CentralValuePolicy if isinstance(obs_space, spaces.Dict) else ActorCriticPolicy
    policy = cls(obs_space, act_space, lambda _: 0.0, net_arch=[8])
    with th.no_grad():
        policy.action_net.weight.zero_()
        policy.action_net.bias.fill_(value)
    return policy


def test_frozen_policy_normalises_with_its_own_statistics_and_cuts_slot_ids():
    policy = ActorCriticPolicy(
        spaces.Box(-np.inf, np.inf, (2,), np.float32), ACT, lambda _: 0.0, net_arch=[]
    )
    with th.no_grad():  # mean action = first input, on every dimension
        policy.action_net.weight.zero_()
        policy.action_net.weight[:, 0] = 1.0
        policy.action_net.bias.zero_()
    norm = ObsNormalizer(np.array([1.0, 0.0]), np.array([4.0, 1.0]))
    frozen = PolicyActor(policy, norm, id_columns=2)
    # a slot row: own observation (2) + one-hot id (2); the solo policy reads the first 2
    rows = np.array([[5.0, 0.0, 1.0, 0.0], [-3.0, 9.0, 0.0, 1.0]], np.float32)
    np.testing.assert_allclose(frozen.mean_actions(rows), [[2.0] * 3, [-2.0] * 3], rtol=1e-6)
    with pytest.raises(ValueError, match="width 1, the policy reads 2 \\+ 2 id columns"):
        frozen.mean_actions(rows[:, :1])


def test_a_frozen_policy_refuses_observations_wider_than_it_was_trained_on():
    """No silent cut: a slot observation of another width names both widths."""
    space = spaces.Dict(
        {
            "obs": spaces.Box(-np.inf, np.inf, (4,), np.float32),
            "state": spaces.Box(-np.inf, np.inf, (6,), np.float32),
        }
    )
    frozen = PolicyActor(constant_policy(0.3, space), name="t")
    np.testing.assert_allclose(frozen.mean_actions(np.zeros((2, 4))), 0.3, rtol=1e-6)
    with pytest.raises(ValueError, match="t: observations of width 5, the policy reads 4"):
        frozen.mean_actions(np.zeros((2, 5)))
    solo = PolicyActor(constant_policy(0.3), name="solo")  # no id columns declared
    with pytest.raises(ValueError, match="width 6, the policy reads 4"):
        solo.mean_actions(np.zeros((2, 6)))


def test_each_row_gets_its_own_groups_teacher_and_teachers_run_on_their_rows_only():
    calls = []

    class Counting(PolicyActor):
        def mean_actions(self, obs, state=None):
            calls.append((self.name, len(obs)))
            return super().mean_actions(obs, state)

    bank = TeacherBank(
        {
            "a": Counting(constant_policy(0.3), name="a"),
            "b": Counting(constant_policy(-0.7), name="b"),
        },
        {"a": ["clip1", "clip2"], "b": ["clip3"]},
    )
    route = bank.teacher_of(["clip3", "clip1", "clip3", "clip2"])
    np.testing.assert_array_equal(route, [1, 0, 1, 0])
    labels = bank.labels(np.zeros((4, 4), np.float32), route)
    np.testing.assert_allclose(labels, [[-0.7] * 3, [0.3] * 3, [-0.7] * 3, [0.3] * 3], rtol=1e-6)
    assert sorted(calls) == [("a", 2), ("b", 2)]  # one batched call each
    calls.clear()
    bank.labels(np.zeros((2, 4), np.float32), np.array([1, 1]))
    assert calls == [("b", 2)]


def test_dict_teachers_read_the_slot_observation():
    space = spaces.Dict(
        {
            "obs": spaces.Box(-np.inf, np.inf, (4,), np.float32),
            "state": spaces.Box(-np.inf, np.inf, (5,), np.float32),
        }
    )
    bank = TeacherBank({"g": PolicyActor(constant_policy(0.5, space))}, {"g": ["c"]})
    out = bank.labels(np.ones((2, 4), np.float32), np.zeros(2, int), np.ones((2, 5), np.float32))
    np.testing.assert_allclose(out, 0.5, rtol=1e-6)


def test_bad_banks_and_routes_are_errors():
    t = PolicyActor(constant_policy(0.0))
    with pytest.raises(ValueError, match="at least one teacher"):
        TeacherBank({}, {})
    with pytest.raises(KeyError, match="no teacher"):
        TeacherBank({"a": t}, {"b": ["x"]})
    with pytest.raises(ValueError, match="one teacher"):
        TeacherBank({"a": t, "b": t}, {"a": ["x"], "b": ["x"]})
    bank = TeacherBank({"a": t}, {"a": ["x"]})
    with pytest.raises(KeyError, match="'y' belongs to no teacher"):
        bank.teacher_of(["x", "y"])
    with pytest.raises(ValueError, match="0..0"):
        bank.labels(np.zeros((1, 4), np.float32), np.array([1]))


def test_the_fast_mean_is_the_distributions_mean():
    space = spaces.Dict(
        {
            "obs": spaces.Box(-np.inf, np.inf, (4,), np.float32),
            "state": spaces.Box(-np.inf, np.inf, (5,), np.float32),
        }
    )
    th.manual_seed(0)
    policy = CentralValuePolicy(space, ACT, lambda _: 0.0, net_arch=[8])
    obs = np.random.default_rng(0).normal(size=(6, 4)).astype(np.float32)
    with th.no_grad():
        want = policy.get_distribution({"obs": th.as_tensor(obs)}).mode().numpy()
    np.testing.assert_allclose(PolicyActor(policy).mean_actions(obs), want, rtol=1e-6)


def test_one_class_one_convention_labels_are_means_executed_actions_are_clipped():
    """The same ``PolicyActor`` labels a student (its mean, as it is) and acts in a scene
    (that mean clipped to its action space, as SB3's ``predict`` does)."""
    from types import SimpleNamespace

    from sb3_synagent.eval.actors import PolicyActor as EvalActor
    from sb3_synagent.policies.frozen import PolicyActor

    assert EvalActor is PolicyActor  # one class, whichever layer names it
    actor = PolicyActor(constant_policy(2.5), name="c")  # a mean past the bound of 1
    np.testing.assert_allclose(actor.mean_actions(np.zeros((2, 4))), 2.5, rtol=1e-6)
    scene = SimpleNamespace(possible_agents=["a0", "a1"], action_space=lambda agent: ACT)
    acts = actor(scene, {"a0": np.zeros(4), "a1": np.ones(4)})
    np.testing.assert_allclose(np.stack([acts["a0"], acts["a1"]]), 1.0)
