"""The hook-based on-policy loop against hand-worked returns, and MAPPO on the self-play env."""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_synagent.algos import MAPPO


class LastStepReward(gym.Env):
    """Three steps, zero observation, reward 1 on the last step only."""

    observation_space = gym.spaces.Box(-1, 1, (2,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(2, np.float32), float(self.t == 3), self.t == 3, False, {}


def test_value_loss_matches_hand_worked_gae_on_a_constant_value(tmp_path):
    gamma, lam, b = 0.9, 0.8, 0.5
    model = MAPPO(
        "MlpPolicy",
        DummyVecEnv([LastStepReward]),
        n_steps=3,
        batch_size=3,
        n_epochs=1,
        gamma=gamma,
        gae_lambda=lam,
        learning_rate=0.0,
        seed=0,
        device="cpu",
    )
    with th.no_grad():  # a critic that says 0.5 everywhere
        model.policy.value_net.weight.zero_()
        model.policy.value_net.bias.fill_(b)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(6)  # two rollouts: SB3 writes an update's figures with the next rollout's
    # by hand: deltas (-0.05, -0.05, 0.5); A2 = 0.5, A1 = -0.05 + 0.72 * 0.5, A0 = -0.05 + 0.72 A1
    a2 = 0.5
    a1 = -0.05 + gamma * lam * a2
    a0 = -0.05 + gamma * lam * a1
    np.testing.assert_allclose(model.rollout_buffer.advantages[:, 0], [a0, a1, a2], atol=1e-6)
    np.testing.assert_allclose(
        model.rollout_buffer.returns[:, 0], np.array([a0, a1, a2]) + b, atol=1e-6
    )
    import csv

    rows = list(csv.DictReader(open(tmp_path / "progress.csv")))
    value_loss = float(rows[-1]["train/value_loss"])
    assert value_loss == pytest.approx(np.mean(np.square([a0, a1, a2])), rel=1e-5)  # unweighted
    # at the first epoch the ratio is 1: the clipped surrogate is minus the mean normalised
    # advantage, zero
    assert abs(float(rows[-1]["train/policy_gradient_loss"])) < 1e-6


def test_mappo_trains_the_central_value_policy_on_the_selfplay_env(agent_dataset, tmp_path):
    from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
    from sb3_synagent.wrappers import SelfPlayVecEnv

    fn = functools.partial(
        CoopManipulationEnv,
        EnvConfig(
            str(agent_dataset.root),
            n_agents=2,
            hands="none",
            duplicate=True,
            action_mode="residual",
        ),
    )
    vec = SelfPlayVecEnv([fn, fn])
    model = MAPPO(
        "CentralValuePolicy",
        vec,
        n_steps=8,
        batch_size=16,
        n_epochs=2,
        seed=0,
        device="cpu",
        policy_kwargs={"critic_obs": "global", "net_arch": {"pi": [32], "vf": [32]}},
    )
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(64)
    after = list(model.policy.parameters())
    assert any(not th.equal(a, b) for a, b in zip(before, after))
    model.save(tmp_path / "mappo.zip")
    again = MAPPO.load(tmp_path / "mappo.zip", env=vec, device="cpu")
    assert again.policy.critic_obs == "global" and again._clip_schedule(1.0) == 0.2
    vec.close()


def test_value_normalisation_learns_standardised_returns(tmp_path):
    gamma, lam, b = 0.9, 0.8, 0.25
    model = MAPPO(
        "MlpPolicy",
        DummyVecEnv([LastStepReward]),
        n_steps=3,
        batch_size=3,
        n_epochs=1,
        gamma=gamma,
        gae_lambda=lam,
        learning_rate=0.0,
        seed=0,
        device="cpu",
        normalize_value=True,
    )
    head = model.policy.value_net.head
    with th.no_grad():
        head.weight.zero_()
        head.bias.fill_(b)  # the head says 0.25: through fresh statistics, a value of 0.25
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(6)
    # first rollout, values 0.25: deltas (-0.025, -0.025, 0.75), returns A + 0.25 by hand
    a2 = 0.75
    a1 = -0.025 + gamma * lam * a2
    a0 = -0.025 + gamma * lam * a1
    returns = np.array([a0, a1, a2]) + b
    prior = 1e-4  # the statistics start from mean 0, variance 1, weight 1e-4
    mean = returns.sum() / (3 + prior)
    var = (prior * 1.0 + 3 * returns.var() + (returns.mean() ** 2) * prior * 3 / (3 + prior)) / (
        3 + prior
    )
    std = np.sqrt(var + 1e-8)
    # the first update reads values b * std + mean, i.e. b on the standardised scale
    want = np.mean((b - (returns - mean) / std) ** 2)  # unweighted (before vf_coef)
    import csv

    rows = list(csv.DictReader(open(tmp_path / "progress.csv")))
    assert float(rows[-1]["train/value_loss"]) == pytest.approx(want, rel=1e-4)
    # and SB3 reads values in return units: head output times std plus mean
    stats = model.policy.value_net
    with th.no_grad():
        assert float(model.policy.predict_values(th.zeros((1, 2)))) == pytest.approx(
            b * float(stats.std) + float(stats.mean), rel=1e-5
        )


def test_normalised_model_saves_and_loads(tmp_path):
    model = MAPPO(
        "MlpPolicy",
        DummyVecEnv([LastStepReward]),
        n_steps=6,
        batch_size=6,
        seed=0,
        device="cpu",
        normalize_value=True,
    )
    model.learn(12)
    model.save(tmp_path / "m.zip")
    again = MAPPO.load(tmp_path / "m.zip", device="cpu")
    obs = th.zeros((1, 2))
    with th.no_grad():
        assert th.allclose(model.policy.predict_values(obs), again.policy.predict_values(obs))
    assert float(again.policy.value_net.count) == pytest.approx(12.0, abs=1e-3)


class ThreadsSeen(LastStepReward):
    """Records torch's thread count at every step (during rollout collection)."""

    seen: list[int] = []

    def step(self, action):
        ThreadsSeen.seen.append(th.get_num_threads())
        return super().step(action)


@pytest.mark.parametrize("rollout_threads, during", [(1, 1), (None, 2)])
def test_rollouts_run_torch_on_rollout_threads_and_updates_on_all(rollout_threads, during):
    before = th.get_num_threads()
    th.set_num_threads(2)
    try:
        ThreadsSeen.seen = []
        model = MAPPO(
            "MlpPolicy",
            DummyVecEnv([ThreadsSeen]),
            n_steps=3,
            batch_size=3,
            n_epochs=1,
            rollout_threads=rollout_threads,
            seed=0,
            device="cpu",
        )
        model.learn(6)
        assert ThreadsSeen.seen == [during] * 6
        assert th.get_num_threads() == 2  # given back for the update and after
    finally:
        th.set_num_threads(before)
    with pytest.raises(ValueError, match="rollout_threads must be at least 1"):
        MAPPO("MlpPolicy", DummyVecEnv([LastStepReward]), rollout_threads=0, device="cpu")
