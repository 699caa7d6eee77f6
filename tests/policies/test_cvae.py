"""The cVAE actor: its KL and schedule by hand, exact PPO ratios with stored latent noise,
deterministic posterior-mean actions, save/load."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_synagent.algos import MAPPO
from sb3_synagent.algos.base import forward_pass
from sb3_synagent.policies.cvae import NOISE, CVAEPolicy, gaussian_kl, ramp
from sb3_synagent.training.runs import read_weights

KW = {
    "latent_dim": 3,
    "encoder_arch": [16],
    "net_arch": {"pi": [16], "vf": [16]},
    "kl_coef": [0.5, 0.1],
    "kl_window": [0, 1000],
}


class Slots(gym.Env):
    """Self-play-like Dict observations: ``"obs"`` (3), ``"condition"`` (3), ``"state"``."""

    observation_space = gym.spaces.Dict(
        {
            "obs": gym.spaces.Box(-10, 10, (3,), np.float32),
            "state": gym.spaces.Box(-10, 10, (4,), np.float32),
            "condition": gym.spaces.Box(-10, 10, (3,), np.float32),
        }
    )
    action_space = gym.spaces.Box(-1, 1, (2,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def _obs(self):
        x = self.np_random.normal(size=6).astype(np.float32)
        return {"obs": x[:3], "state": np.tile(x[:2], 2), "condition": x[3:]}

    def step(self, action):
        self.t += 1
        reward = -float(np.sum((action - 0.3) ** 2))
        return self._obs(), reward, False, self.t == 8, {}


def _model(**kw):
    vec = DummyVecEnv([Slots for _ in range(4)])
    vec.seed(0)
    kwargs = {"n_steps": 16, "batch_size": 32, "n_epochs": 2, "seed": 0, "device": "cpu"}
    return MAPPO("CVAEPolicy", vec, policy_kwargs={**KW, **kw}, **kwargs)


def test_kl_to_the_standard_and_to_a_learned_prior_by_hand():
    mu, logvar = th.tensor([[1.0, 0.0]]), th.tensor([[0.0, math.log(2.0)]])
    # 0.5 * [(1 + 1 - 1 - 0) + (0 + 2 - 1 - ln 2)]
    want = 0.5 * (1.0 + 1.0 - math.log(2.0))
    assert float(gaussian_kl(mu, logvar, None, None)) == pytest.approx(want, rel=1e-6)
    # N(0, 1) against N(1, 4): 0.5 * [ln 4 - 0 + (1 + 1) / 4 - 1]
    kl = gaussian_kl(th.zeros(1, 1), th.zeros(1, 1), th.ones(1, 1), th.full((1, 1), math.log(4)))
    assert float(kl) == pytest.approx(0.5 * (math.log(4.0) + 0.5 - 1.0), rel=1e-6)
    assert float(gaussian_kl(th.zeros(1, 4), th.zeros(1, 4), None, None)) == 0.0


def test_kl_weight_ramps_between_its_ends_over_its_window():
    assert ramp(0, 1.0, 0.0, (100, 300)) == 1.0
    assert ramp(100, 1.0, 0.0, (100, 300)) == 1.0
    assert ramp(150, 1.0, 0.0, (100, 300)) == pytest.approx(0.75)
    assert ramp(300, 1.0, 0.0, (100, 300)) == 0.0
    assert ramp(10_000, 0.001, 0.01, (0, 10)) == 0.01
    model = _model()
    model.num_timesteps = 250
    assert model.policy_term_weight("kl") == pytest.approx(0.5 - 0.4 * 0.25)


def test_the_decoder_never_reads_the_condition_and_the_encoder_does():
    policy = _model().policy
    obs = {"obs": th.randn(5, 3), "state": th.randn(5, 4), "condition": th.randn(5, 3)}
    changed = {**obs, "condition": obs["condition"] + 1.0}
    with th.no_grad():
        assert not th.allclose(
            policy.posterior(*policy.actor_features(obs))[0],
            policy.posterior(*policy.actor_features(changed))[0],
        )
    # the decoder's input: z (3) and "obs" (3), nothing else
    assert policy.mlp_extractor.policy_net[0].in_features == 3 + 3
    assert policy.encoder[0].in_features == 3 + 3


class RecordedRatios(MAPPO):
    """The first minibatch's ratio with the stored noise, and with fresh noise instead."""

    def policy_loss(self, batch, advantages, out, logs):
        if not hasattr(self, "ratios"):
            with th.no_grad():
                fresh = self.policy.sample_noise(len(batch.actions))
                dist, _, _ = forward_pass(self.policy, batch.observations, fresh)
                self.ratios = (
                    th.exp(out["log_prob"] - batch.old_log_prob).detach(),
                    th.exp(dist.log_prob(batch.actions) - batch.old_log_prob),
                )
        return super().policy_loss(batch, advantages, out, logs)


def test_ppo_ratio_is_one_with_the_stored_noise_and_not_without():
    vec = DummyVecEnv([Slots for _ in range(4)])
    model = RecordedRatios(
        "CVAEPolicy", vec, n_steps=16, batch_size=32, n_epochs=2, seed=0, device="cpu",
        policy_kwargs=KW,
    )  # fmt: skip
    assert model.rollout_buffer.extra_shapes == {NOISE: (3,)}
    model.learn(64)
    stored, fresh = model.ratios
    np.testing.assert_allclose(stored.numpy(), 1.0, atol=1e-5)
    assert np.abs(fresh.numpy() - 1.0).max() > 1e-2  # the test can fail


def test_the_kl_term_is_in_the_loss_and_logged():
    model = _model()
    model.learn(64)
    values = model.logger.name_to_value
    assert values["train/kl"] > 0
    assert values["train/kl_weight"] == pytest.approx(model.policy_term_weight("kl"), rel=0.3)


def test_posterior_mean_actions_are_deterministic_and_samples_are_not():
    model = _model()
    obs = model.env.reset()
    a1, _ = model.predict(obs, deterministic=True)
    a2, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a1, a2)
    s1, _ = model.predict(obs, deterministic=False)
    s2, _ = model.predict(obs, deterministic=False)
    assert not np.allclose(s1, s2)
    with th.no_grad():
        t = {k: th.as_tensor(v) for k, v in obs.items()}
        mean = model.policy.mean_actions(t).numpy()
    np.testing.assert_allclose(np.clip(mean, -1, 1), a1, rtol=1e-6)


def test_save_and_load_give_the_same_deterministic_action(tmp_path):
    model = _model(prior="learned")
    model.learn(32)
    model.save(tmp_path / "cvae.zip")
    obs = model.env.reset()
    want, _ = model.predict(obs, deterministic=True)
    loaded = MAPPO.load(tmp_path / "cvae.zip", env=model.env, device="cpu")
    got, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(want, got)
    # a run folder's way: the constructor values as JSON, the tensors alone
    params = json.loads(json.dumps({k: KW[k] for k in KW} | {"prior": "learned"}))
    rebuilt = CVAEPolicy(model.observation_space, model.action_space, lambda _: 0.0, **params)
    rebuilt.load_state_dict(read_weights(tmp_path / "cvae.zip"))
    with th.no_grad():
        t = {k: th.as_tensor(v) for k, v in obs.items()}
        np.testing.assert_allclose(np.clip(rebuilt.mean_actions(t).numpy(), -1, 1), want, rtol=1e-6)


def test_bad_settings_are_refused_naming_them():
    with pytest.raises(ValueError, match="prior"):
        _model(prior="vamp")
    with pytest.raises(ValueError, match="logvar_clamp"):
        _model(logvar_clamp=[2, -5])
    with pytest.raises(ValueError, match="kl_window"):
        _model(kl_window=[10, 5])


def test_a_space_without_the_condition_group_is_refused():
    policy_space = gym.spaces.Dict(
        {"obs": gym.spaces.Box(-1, 1, (3,)), "state": gym.spaces.Box(-1, 1, (4,))}
    )
    with pytest.raises(KeyError, match="condition_terms"):
        CVAEPolicy(policy_space, Slots.action_space, lambda _: 0.0)


def test_the_noise_contract_is_a_protocol_and_sb3s_api_refuses_to_guess_the_noise():
    """``isinstance(policy, NoisePolicy)``, not attribute strings; ``evaluate_actions``
    without the stored noise raises (SB3's PPO would get wrong ratios); with it, its
    log-probs are the ones the rollout's sample had; an unknown loss-term name is an error."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.policies import ActorCriticPolicy

    from sb3_synagent.policies.protocols import NoisePolicy

    model = _model()
    policy = model.policy
    assert isinstance(policy, NoisePolicy)
    plain = ActorCriticPolicy(Slots.observation_space["obs"], Slots.action_space, lambda _: 0.0)
    assert not isinstance(plain, NoisePolicy)
    obs = {
        k: th.as_tensor(np.stack([Slots().observation_space[k].sample()] * 5))
        for k in Slots.observation_space
    }
    noise = policy.sample_noise(5)
    with th.no_grad():
        dist, _, _ = policy.distribution_and_values(obs, noise)
        actions = dist.get_actions()
        _, log_prob, _ = policy.evaluate_actions(obs, actions, noise)
    np.testing.assert_allclose(log_prob.numpy(), dist.log_prob(actions).numpy(), rtol=1e-6)
    with pytest.raises(ValueError, match="needs the latent noise"):
        policy.evaluate_actions(obs, actions)
    with pytest.raises(KeyError, match="no loss term 'kl_wieght'"):
        policy.loss_term_weight("kl_wieght", 0)
    assert policy.loss_term_weight("kl", 0) == pytest.approx(0.5)
    sb3 = PPO(CVAEPolicy, model.env, n_steps=16, batch_size=32, n_epochs=1, device="cpu",
              policy_kwargs=KW)  # fmt: skip
    with pytest.raises(ValueError, match="SB3's PPO does not keep it"):
        sb3.learn(64)
