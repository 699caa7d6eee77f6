"""The centralised-value policy: what the actor and the critic read, and save/load."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
from sb3_synagent.policies import CentralValuePolicy
from sb3_synagent.wrappers import SelfPlayVecEnv


@pytest.fixture(scope="module")
def vec(agent_dataset):
    fn = functools.partial(
        CoopManipulationEnv,
        EnvConfig(str(agent_dataset.root), n_agents=2, hands="none", duplicate=True),
    )
    env = SelfPlayVecEnv([fn])
    yield env
    env.close()


def _model(vec, critic_obs):
    return PPO(
        CentralValuePolicy,
        vec,
        n_steps=8,
        batch_size=8,
        seed=0,
        device="cpu",
        policy_kwargs={"critic_obs": critic_obs, "net_arch": {"pi": [32], "vf": [32]}},
    )


@pytest.mark.parametrize("critic_obs", ["local", "global"])
def test_the_critic_reads_the_state_only_when_global(vec, critic_obs):
    model = _model(vec, critic_obs)
    vec.seed(0)
    obs = vec.reset()
    policy = model.policy
    t, _ = policy.obs_to_tensor(obs)
    moved = {k: v.clone() for k, v in t.items()}
    moved["state"] = moved["state"] + 1.0
    with th.no_grad():
        v0, v1 = policy.predict_values(t), policy.predict_values(moved)
        a0 = policy.get_distribution(t).distribution.mean
        a1 = policy.get_distribution(moved).distribution.mean
    assert th.equal(a0, a1)  # the actor never reads the state
    assert (not th.allclose(v0, v1)) == (critic_obs == "global")
    assert policy.vf_features_extractor.features_dim == (
        vec.observation_space["obs"].shape[0]
        + (vec.observation_space["state"].shape[0] if critic_obs == "global" else 0)
    )


def test_agents_of_a_scene_share_the_actor(vec):
    model = _model(vec, "local")
    vec.seed(0)
    obs = vec.reset()
    # the same observation (id included) gives the same action in either slot: one network
    same = {k: np.stack([v[0], v[0]]) for k, v in obs.items()}
    actions, _ = model.predict(same, deterministic=True)
    # to float rounding: run after other tests in one process (seen: after the shipped
    # students' tests) the BLAS may round two rows of one batch differently; two networks
    # would differ by far more
    np.testing.assert_allclose(actions[0], actions[1], rtol=0, atol=1e-6)
    assert sum(1 for m in model.policy.modules() if isinstance(m, th.nn.Linear)) == 4


def test_save_and_load_keep_arguments_actions_and_values(vec, tmp_path):
    model = _model(vec, "global")
    model.learn(16)
    path = tmp_path / "m.zip"
    model.save(path)
    again = PPO.load(path, env=vec, device="cpu")
    assert again.policy.critic_obs == "global"
    vec.seed(1)
    obs = vec.reset()
    a, _ = model.predict(obs, deterministic=True)
    b, _ = again.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a, b)
    t, _ = model.policy.obs_to_tensor(obs)
    with th.no_grad():
        assert th.allclose(model.policy.predict_values(t), again.policy.predict_values(t))


def test_plain_box_observations_are_refused():
    from gymnasium import spaces

    with pytest.raises(TypeError, match="SelfPlayVecEnv"):
        CentralValuePolicy(spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), lambda _: 1e-3)
