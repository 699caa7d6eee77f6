"""The hook base's own rollout against SB3's, and the rollout hooks with buffer extras."""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_synagent.algos import MAPPO
from sb3_synagent.algos.base import RolloutAction, distribution_and_values
from sb3_synagent.algos.buffers import ExtrasDictRolloutBuffer, ExtrasRolloutBuffer


class Counter(gym.Env):
    """Observation (env id, step); episodes cut by a time limit of 3 (truncated)."""

    observation_space = gym.spaces.Box(-100, 100, (2,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (2,), np.float32)

    def __init__(self, ident: int):
        self.ident = ident

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def _obs(self):
        return np.array([self.ident, self.t], np.float32)

    def step(self, action):
        self.t += 1
        return self._obs(), float(np.sum(action)), False, self.t == 3, {}


def _collected(model, collect) -> dict[str, np.ndarray]:
    from stable_baselines3.common.callbacks import CallbackList

    model._setup_learn(model.n_steps * model.n_envs, CallbackList([]))
    callback = CallbackList([])
    callback.init_callback(model)
    collect(model, model.env, callback, model.rollout_buffer, model.n_steps)
    buf = model.rollout_buffer
    return {
        name: np.array(getattr(buf, name))
        for name in ("actions", "rewards", "values", "log_probs", "advantages", "returns")
    } | {f"obs_{k}": np.array(v) for k, v in buf.observations.items()}


def test_the_bases_rollout_gives_sb3s_on_the_selfplay_env(agent_dataset):
    """Same seed, same scenes: the hook base's rollout stores exactly SB3's actions,
    observations and log-probs, and SB3's rewards with time-limit bootstraps (batched here)."""
    from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
    from sb3_synagent.wrappers import SelfPlayVecEnv

    config = EnvConfig(
        str(agent_dataset.root), n_agents=2, hands="none", duplicate=True, max_episode_steps=5
    )
    out = []
    for collect in (OnPolicyAlgorithm.collect_rollouts, MAPPO.collect_rollouts):
        vec = SelfPlayVecEnv([functools.partial(CoopManipulationEnv, config)] * 2, threads=1)
        model = MAPPO(
            "CentralValuePolicy",
            vec,
            n_steps=12,
            seed=4,
            device="cpu",
            policy_kwargs={"critic_obs": "global", "net_arch": [16]},
        )
        cut: list[int] = []
        bootstrap = model._bootstrap_time_limits

        def counted(rewards, dones, infos, bootstrap=bootstrap):
            cut.append(sum(bool(i.get("TimeLimit.truncated")) for i in infos))
            bootstrap(rewards, dones, infos)

        model._bootstrap_time_limits = counted  # type: ignore[method-assign]
        out.append(_collected(model, collect))
        vec.close()
    assert sum(cut) >= 2  # ours bootstrapped time-limited slots (a scene cut: its 2 slots)
    sb3, ours = out
    for key in sb3:
        if key in ("rewards", "advantages", "returns"):  # values batched: float rounding only
            np.testing.assert_allclose(ours[key], sb3[key], rtol=1e-5, atol=1e-6)
        else:
            np.testing.assert_array_equal(ours[key], sb3[key], err_msg=key)


class TeacherAct(MAPPO):
    """Executes action (ident, -ident) in odd envs; stores env id and step as extras."""

    def rollout_extras(self):
        return {"tag": (2,), "teacher": ()}

    def rollout_action(self, obs, distribution):
        actions = distribution.get_actions()
        odd = th.as_tensor(np.arange(self.n_envs) % 2 == 1)
        fixed = th.stack([obs[:, 0] / 10, -obs[:, 0] / 10], 1)
        executed = th.where(odd[:, None], fixed, actions)
        return RolloutAction(
            executed,
            distribution.log_prob(executed),
            {"tag": obs.numpy(), "teacher": odd.float().numpy()},
        )


def test_rollout_action_executes_and_stores_extras_aligned_with_their_samples():
    venv = DummyVecEnv([functools.partial(Counter, i) for i in range(4)])
    model = TeacherAct("MlpPolicy", venv, n_steps=6, batch_size=8, n_epochs=1, seed=0, device="cpu")
    assert isinstance(model.rollout_buffer, ExtrasRolloutBuffer)
    model.learn(24)
    buf = model.rollout_buffer
    acts = np.asarray(buf.actions)  # flattened by the update: (steps * envs, 2)
    assert acts.shape == (24, 2)
    obs = np.asarray(buf.observations).reshape(24, 2)
    odd = obs[:, 0] % 2 == 1
    np.testing.assert_allclose(acts[odd], np.stack([obs[odd, 0], -obs[odd, 0]], 1) / 10, atol=1e-6)
    for batch in buf.get(5):
        np.testing.assert_array_equal(batch.extras["tag"].numpy(), batch.observations.numpy())
        np.testing.assert_array_equal(
            batch.extras["teacher"].numpy(), (batch.observations[:, 0] % 2 == 1).float().numpy()
        )


def test_stored_log_prob_is_the_policys_of_the_executed_action():
    venv = DummyVecEnv([functools.partial(Counter, i) for i in range(2)])
    model = TeacherAct("MlpPolicy", venv, n_steps=3, seed=1, device="cpu", learning_rate=0.0)
    model.learn(6)
    buf = model.rollout_buffer
    obs = th.as_tensor(np.asarray(buf.observations).reshape(-1, 2))
    with th.no_grad():
        dist, _ = distribution_and_values(model.policy, obs)
        want = dist.log_prob(th.as_tensor(np.asarray(buf.actions).reshape(-1, 2)))
    np.testing.assert_allclose(np.asarray(buf.log_probs).reshape(-1), want.numpy(), rtol=1e-5)


def test_extras_buffer_checks_the_extras_it_is_given():
    space = gym.spaces.Box(-1, 1, (2,), np.float32)
    buf = ExtrasRolloutBuffer(2, space, space, n_envs=1, extras={"label": (2,)})
    row = (np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1), np.zeros(1), th.zeros(1), th.zeros(1))
    with pytest.raises(KeyError, match=r"missing \['label'\]"):
        buf.add(*row)
    with pytest.raises(KeyError, match=r"unknown \['other'\]"):
        buf.add(*row, extras={"label": np.ones((1, 2)), "other": 1})
    buf.add(*row, extras={"label": np.ones((1, 2))})
    dict_buf = ExtrasDictRolloutBuffer(
        1, gym.spaces.Dict({"obs": space}), space, n_envs=1, extras={"x": ()}
    )
    assert dict_buf.extras["x"].shape == (1, 1)


def test_a_plain_buffer_is_refused_when_the_algorithm_stores_extras():
    venv = DummyVecEnv([functools.partial(Counter, 0)])
    with pytest.raises(TypeError, match="extras buffer"):
        TeacherAct("MlpPolicy", venv, rollout_buffer_class=RolloutBuffer, device="cpu")


def test_loss_hooks_get_the_distribution_and_weights_scale_the_terms(tmp_path):
    seen = {}

    class Weighted(MAPPO):
        def loss_weights(self):
            return 0.0, 2.0

        def auxiliary_losses(self, batch, out, logs):
            seen["mean"] = out["distribution"].distribution.mean.shape
            return {}

    venv = DummyVecEnv([functools.partial(Counter, i) for i in range(2)])
    model = Weighted("MlpPolicy", venv, n_steps=4, batch_size=8, n_epochs=1, seed=0, device="cpu")
    before = {n: p.detach().clone() for n, p in model.policy.named_parameters()}
    model.learn(8)
    assert seen["mean"] == (8, 2)
    moved = {n for n, p in model.policy.named_parameters() if not th.equal(p, before[n])}
    # no actor term: only the critic's layers move (the shared extractor is a flatten)
    actor = ("action_net", "log_std", "mlp_extractor.policy_net")
    assert moved and all(not n.startswith(actor) for n in moved), moved
    assert any(n.startswith("value_net") for n in moved)
