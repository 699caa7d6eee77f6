"""Behaviour cloning of the actor onto open-loop PD tracking of the reference."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

from sb3_synagent.algos.cloning import fit_actor, reference_samples
from sb3_synagent.envs.single import SingleAgentEnv


def _venv(dataset, n_envs=2):
    kwargs = {"dataset": str(dataset.root), "hands": "none", "action_mode": "absolute"}
    return make_vec_env(SingleAgentEnv, n_envs=n_envs, seed=0, env_kwargs=kwargs)


def test_reference_samples_pair_each_state_with_its_reference_action(agent_dataset):
    venv = _venv(agent_dataset)
    obs, actions = reference_samples(venv, 25)
    assert obs.shape == (25,) + venv.observation_space.shape
    assert actions.shape == (25,) + venv.action_space.shape
    assert np.all(np.abs(actions) <= 1.0) and np.abs(actions).max() > 0.05
    # the first row of each env is its reset state; its action is that env's own reference
    # action at that step (re-derived here from a fresh env with the same seed)
    fresh = _venv(agent_dataset)
    fresh.reset()
    assert np.allclose(actions[:2], np.stack(fresh.env_method("reference_action")))
    with pytest.raises(ValueError, match="at least one sample"):
        reference_samples(venv, 0)


def test_fit_actor_moves_the_mean_onto_the_targets_and_leaves_the_critic(agent_dataset):
    venv = _venv(agent_dataset)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", policy_kwargs={"net_arch": [64]})
    obs, actions = reference_samples(venv, 400)
    critic = {
        k: v.clone()
        for k, v in model.policy.state_dict().items()
        if "value_net" in k or k == "log_std"
    }
    before = np.mean((model.predict(obs, deterministic=True)[0] - actions) ** 2)
    losses = fit_actor(model.policy, obs, actions, epochs=40, batch_size=64)
    after = np.mean((model.predict(obs, deterministic=True)[0] - actions) ** 2)
    assert losses[-1] < 0.2 * losses[0] and after < 0.2 * before
    state = model.policy.state_dict()
    assert all(np.array_equal(state[k].numpy(), v.numpy()) for k, v in critic.items())
    with pytest.raises(ValueError, match="400 observations but 3 actions"):
        fit_actor(model.policy, obs, actions[:3], epochs=1)


def test_noisy_tracking_visits_other_states_and_keeps_the_reference_labels(agent_dataset):
    clean_obs, clean_act = reference_samples(_venv(agent_dataset, 1), 12)
    obs, act = reference_samples(_venv(agent_dataset, 1), 12, noise=0.05, seed=3)
    again, _ = reference_samples(_venv(agent_dataset, 1), 12, noise=0.05, seed=3)
    np.testing.assert_array_equal(obs, again)  # seeded
    np.testing.assert_array_equal(obs[0], clean_obs[0])  # the same start, then other states
    assert not np.allclose(obs[1:], clean_obs[1:], atol=1e-4)
    # each label is the noise-free reference action of the step it was seen at: with the
    # same (reset-only) episodes the reference frames match while the states do not
    np.testing.assert_allclose(act, clean_act, atol=1e-6)
    with pytest.raises(ValueError, match="noise must be >= 0"):
        reference_samples(_venv(agent_dataset, 1), 5, noise=-0.1)
