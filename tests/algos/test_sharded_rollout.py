"""The policy acting in the scene shards: the loop's rollouts and training, to float32 rounding.

A shard runs the forward pass on its own rows, and a BLAS may round a row differently with
the batch's size: on one machine the buffers and weights matched to the bit, on another
(2026-12-17) the actions by 2.4e-7 and, through 48 physics steps and ``VecNormalize``'s
scaling, the observations by 1.4e-6. A wrong noise row, shard order or weight would differ
by orders of magnitude more."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from stable_baselines3.common.vec_env import VecNormalize

from sb3_synagent.algos import MAPPO
from sb3_synagent.algos.sharded_rollout import ShardPolicy, why_not_sharded
from sb3_synagent.wrappers import SelfPlayVecEnv, ShardedVecEnv

from ..wrappers.test_selfplay import _make  # the duplicated-agent scene of a clip folder

HP = {
    "n_steps": 16,
    "batch_size": 32,
    "n_epochs": 2,
    "policy_kwargs": {"net_arch": {"pi": [32], "vf": [32]}},
}


def _fns(root):
    # time limits inside the rollout: resets and time-limit bootstraps in both shards
    return [functools.partial(_make, root, max_steps=m) for m in (7, None, 11)]


@pytest.fixture(scope="module")
def sharded(agent_dataset):
    env = ShardedVecEnv(_fns(agent_dataset.root), processes=2)  # scenes 0, 1 here; 2 there
    yield env
    env.close()


def _trained(env, **kwargs):
    model = MAPPO("CentralValuePolicy", env, seed=0, device="cpu", **HP, **kwargs)
    model.learn(3 * HP["n_steps"] * env.num_envs)
    buf = model.rollout_buffer
    out = {k: getattr(buf, k).copy() for k in ("actions", "rewards", "values", "log_probs")}
    out["episode_starts"] = buf.episode_starts.copy()
    out["obs"] = buf.observations["obs"].copy()
    out["params"] = np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])
    return model, out


def _normalised(env, normalize):
    return VecNormalize(env, norm_obs_keys=["obs"]) if normalize else env


@pytest.mark.parametrize("normalize", [False, True], ids=["plain", "VecNormalize"])
def test_the_policy_acting_in_the_shards_trains_exactly_as_the_loop(
    agent_dataset, sharded, normalize, tmp_path
):
    loop = SelfPlayVecEnv(_fns(agent_dataset.root), threads=1)
    try:
        _, want = _trained(_normalised(loop, normalize))
    finally:
        loop.close()
    env = _normalised(sharded, normalize)
    model, got = _trained(env)
    assert why_not_sharded(model, env) is None and model._sharded is not None
    model.save(tmp_path / "model.zip")  # the workers' handles are not saved
    assert MAPPO.load(tmp_path / "model.zip", device="cpu").num_timesteps == model.num_timesteps
    assert got["episode_starts"][1:].any()  # episodes ended inside the rollouts
    for key, value in want.items():  # the third rollout, and the weights after three updates
        np.testing.assert_allclose(got[key], value, rtol=1e-6, atol=1e-5, err_msg=key)  # float32


class ChoosesItsOwn(MAPPO):
    def rollout_action(self, obs, distribution):
        return super().rollout_action(obs, distribution)


def test_what_cannot_act_in_the_shards_says_why_and_rolls_out_the_plain_way(agent_dataset, sharded):
    model = ChoosesItsOwn("CentralValuePolicy", sharded, seed=0, device="cpu", **HP)
    assert "chooses the executed actions" in why_not_sharded(model, sharded)
    model.learn(HP["n_steps"] * sharded.num_envs)  # the VecEnv's own step, on the shards
    assert getattr(model, "_sharded", None) is None

    class ChangesActions(VecNormalize):  # a wrapper whose step_async may alter the actions
        def step_async(self, actions):
            super().step_async(actions)

    wrapped = ChangesActions(sharded, norm_obs_keys=["obs"])
    other = MAPPO("CentralValuePolicy", wrapped, seed=0, device="cpu", **HP)
    assert "leave the actions alone" in why_not_sharded(other, wrapped)
    sde = MAPPO("CentralValuePolicy", sharded, seed=0, device="cpu", use_sde=True, **HP)
    assert "gSDE" in why_not_sharded(sde, sharded)
    loop = SelfPlayVecEnv(_fns(agent_dataset.root)[:1])
    try:
        plain = MAPPO("CentralValuePolicy", loop, seed=0, device="cpu", **HP)
        assert "not a ShardedVecEnv" in why_not_sharded(plain, loop)
    finally:
        loop.close()


def test_a_worker_without_an_actor_says_so(agent_dataset):
    env = ShardedVecEnv(_fns(agent_dataset.root)[:2], processes=2)
    try:
        obs = env.reset()
        model = MAPPO("CentralValuePolicy", env, seed=0, device="cpu", **HP)
        box = env.action_space
        local = ShardPolicy(model.policy, box.low, box.high)
        noise = np.zeros((env.num_envs, *box.shape), np.float32)
        with pytest.raises(RuntimeError, match="before set_actor"):
            env.act_async(obs, noise, local)
    finally:
        env.close()
