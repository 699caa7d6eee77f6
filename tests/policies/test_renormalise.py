"""Folding new observation statistics into a policy's first layers keeps what it computes."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecNormalize

from sb3_synagent.algos import MAPPO
from sb3_synagent.pipeline.starts import refit_obs_statistics
from sb3_synagent.policies import CentralValuePolicy
from sb3_synagent.policies.renormalise import fold_normalisation, reading_layers
from sb3_synagent.wrappers import SelfPlayVecEnv

from ..wrappers.test_selfplay import _make

EPS = 1e-8


def _policy(critic_obs: str, net_arch) -> CentralValuePolicy:
    space = spaces.Dict(
        {
            "obs": spaces.Box(-np.inf, np.inf, (5,), np.float32),
            "state": spaces.Box(-np.inf, np.inf, (3,), np.float32),
        }
    )
    th.manual_seed(0)
    return CentralValuePolicy(
        space,
        spaces.Box(-1, 1, (2,), np.float32),
        lambda _: 1e-3,
        critic_obs=critic_obs,
        net_arch=net_arch,
    )


def _outputs(policy, obs: np.ndarray, state: np.ndarray, mean, var):
    normed = np.clip((obs - mean) / np.sqrt(var + EPS), -10, 10)
    batch = {"obs": th.as_tensor(normed, dtype=th.float32), "state": th.as_tensor(state)}
    with th.no_grad():
        dist = policy.get_distribution(batch)
        return dist.distribution.mean.numpy(), policy.predict_values(batch).numpy()


@pytest.mark.parametrize(
    ("critic_obs", "net_arch"),
    [("local", {"pi": [16, 8], "vf": [16]}), ("global", {"pi": [16], "vf": [8]}), ("local", [])],
    ids=["local", "global", "no-hidden-layers"],
)
def test_the_folded_policy_on_new_statistics_computes_what_it_did_on_the_old(critic_obs, net_arch):
    policy = _policy(critic_obs, net_arch)
    rng = np.random.default_rng(0)
    old = (rng.normal(size=5), rng.uniform(0.5, 2.0, 5))
    new = (rng.normal(size=5), rng.uniform(0.1, 4.0, 5))
    obs = new[0] + rng.normal(size=(64, 5)) * np.sqrt(new[1])  # nothing clipped under either
    state = rng.normal(size=(64, 3)).astype(np.float32)
    want = _outputs(policy, obs, state, *old)
    assert fold_normalisation(policy, "obs", old, new) == 2  # the actor's and the critic's
    got = _outputs(policy, obs, state, *new)
    np.testing.assert_allclose(got[0], want[0], atol=1e-5)
    np.testing.assert_allclose(got[1], want[1], atol=1e-5)
    # and the inputs did change: the unfolded policy on the new statistics acts otherwise
    assert not np.allclose(_outputs(_policy(critic_obs, net_arch), obs, state, *new)[0], want[0])


def test_a_one_layer_fold_matches_the_hand_worked_weights():
    policy = _policy("local", {"pi": [1], "vf": [1]})
    layer = reading_layers(policy, "obs")[0][0]
    with th.no_grad():
        layer.weight.copy_(th.tensor([[1.0, 2.0, 0.0, 0.0, -1.0]]))
        layer.bias.fill_(0.5)
    # s_old = 2 (var 4), s_new = 1 (var 1): weights halve; mean 1 -> 3: bias += w * (3 - 1) / 2
    old = (np.ones(5), np.full(5, 4.0 - EPS))
    new = (np.full(5, 3.0), np.full(5, 1.0 - EPS))
    fold_normalisation(policy, "obs", old, new)
    np.testing.assert_allclose(
        layer.weight.detach().numpy(), [[0.5, 1.0, 0.0, 0.0, -0.5]], atol=1e-6
    )
    np.testing.assert_allclose(layer.bias.detach().numpy(), [0.5 + (1 + 2 - 1) * 1.0], atol=1e-6)


def test_the_critic_of_global_state_is_folded_only_in_its_observation_columns():
    policy = _policy("global", {"pi": [4], "vf": [4]})
    critic, start = reading_layers(policy, "obs")[1]
    before = critic.weight[:, 5:].clone()
    fold_normalisation(policy, "obs", (np.zeros(5), np.ones(5)), (np.ones(5), np.full(5, 9.0)))
    assert start == 0
    assert th.equal(critic.weight[:, 5:], before)  # the un-normalised "state" columns


def test_refit_statistics_on_a_real_scene_fits_them_and_keeps_the_actions(agent_dataset, tmp_path):
    env = VecNormalize(
        SelfPlayVecEnv([functools.partial(_make, agent_dataset.root)] * 2, threads=1),
        norm_obs_keys=["obs"],
    )
    try:
        model = MAPPO(
            "CentralValuePolicy", env, seed=0, device="cpu", n_steps=8, batch_size=16,
            policy_kwargs={"net_arch": {"pi": [16], "vf": [16]}},
        )  # fmt: skip
        rms = env.obs_rms["obs"]
        refit_obs_statistics(model, steps=6)  # fitted, then made a misfit:
        rms.mean, rms.var = rms.mean + 2 * np.sqrt(rms.var), rms.var / 4
        old_mean, old_var = rms.mean.copy(), rms.var.copy()
        env.clip_obs = 1e9  # the fold is exact where nothing is clipped: compare unclipped
        probe = env.venv.reset()
        want = model.policy.predict(env.normalize_obs(probe), deterministic=True)[0]
        figures = refit_obs_statistics(model, steps=6)
        got = model.policy.predict(env.normalize_obs(probe), deterministic=True)[0]
    finally:
        env.close()
    samples = 6 * 4  # 6 steps x 2 scenes x 2 agents
    assert figures["obs"]["samples"] == samples and rms.count == samples
    assert figures["obs"]["mean_square_before"]["median"] > 4.0  # the misfit was seen
    assert figures["obs"]["mean_square_after"]["median"] == pytest.approx(1.0, abs=0.01)
    refit = rms.var != old_var
    assert 0 < refit.sum() == figures["obs"]["dims_refit"]
    np.testing.assert_array_equal(rms.mean[~refit], old_mean[~refit])  # still dims kept
    np.testing.assert_allclose(got, want, atol=1e-4)
