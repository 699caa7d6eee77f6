"""Rollouts with the policy acting where the scenes step: one training on every core.

With the scenes split across processes (:class:`~sb3_synagent.wrappers.ShardedVecEnv`), the
environment alone in the workers does not pay on a 2-core machine: each step the calling
process still runs the policy for every slot while the workers wait, and waits for them in
turn. Here each worker also holds a copy of the policy (:class:`ShardPolicy`, its weights sent
after every update) and runs it on its own slots, so a step is one message per worker and the
forward passes, physics, observations and rewards of the shards all run at once; processes,
unlike threads, are not held back by the GIL where there are more cores (how it compares:
``docs/results/throughput.md``).

The sample stays the one the policy would draw in one process: the calling process draws the
standard-normal noise of the whole batch exactly as SB3's ``DiagGaussianDistribution.sample``
does (one ``normal_()`` of shape ``(n_envs, *action_shape)`` on torch's generator) and every
shard executes ``mean + noise * std`` for its rows. So a sharded rollout gives the loop's
actions, log-probabilities, values, observations and rewards to float rounding (a test), and
training keeps its seed's course; only the forward passes run on fewer rows at a time (a BLAS
may round rows differently with the batch's size: float rounding, not another course).

It applies to the algorithms that execute the policy's own sample (:func:`why_not_sharded`
says why another does not: a hook choosing other actions, a policy keeping its sampling noise,
gSDE, a squashed or non-Gaussian distribution); those roll out through the VecEnv's plain
``step`` as before, on the same sharded scenes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import VecEnvWrapper

from sb3_synagent.algos.forward import policy_latents
from sb3_synagent.policies.protocols import NoisePolicy
from sb3_synagent.wrappers.sharded import ShardedVecEnv

_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))


class ShardPolicy:
    """A policy's rollout sample for some slots given the noise (see the module).

    :param policy: the actor-critic; in a worker, a copy made by unpickling this object
    :param low, high: the action space's bounds (the executed actions are clipped to them)
    """

    def __init__(self, policy: ActorCriticPolicy, low: np.ndarray, high: np.ndarray):
        self.policy = policy
        self.low, self.high = low, high

    def __setstate__(self, state: dict) -> None:
        # unpickled only in a worker: one torch thread per process, as each shard has one core
        self.__dict__.update(state)
        th.set_num_threads(1)

    def load(self, weights: dict[str, np.ndarray]) -> None:
        self.policy.load_state_dict({k: th.from_numpy(v) for k, v in weights.items()})

    def act(self, obs: dict[str, np.ndarray], noise: np.ndarray) -> dict[str, np.ndarray]:
        """``actions`` (mean + noise * std), ``clipped`` (to execute), ``values`` and
        ``log_prob`` of the policy for these rows: SB3's forward pass, diagonal Gaussian and
        log-probability operation for operation (the same floats), without building
        distribution objects (a third of a forward pass on a few rows)."""
        policy = self.policy
        with th.no_grad():
            obs_tensor = obs_as_tensor(obs, policy.device)  # type: ignore[arg-type]
            latent_pi, latent_vf = policy_latents(policy, obs_tensor)
            mean = policy.action_net(latent_pi)
            std = th.ones_like(mean) * policy.log_std.exp()
            actions = mean + th.as_tensor(noise, device=mean.device) * std
            log_prob = (  # torch's Normal.log_prob, summed over the action's dimensions
                -((actions - mean) ** 2) / (2 * std**2) - std.log() - _LOG_SQRT_2PI
            ).sum(dim=1)
            values = policy.value_net(latent_vf)
        taken = actions.cpu().numpy()
        return {
            "actions": taken,
            "clipped": np.clip(taken, self.low, self.high),
            "values": values.cpu().numpy(),
            "log_prob": log_prob.cpu().numpy(),
        }


def weights_of(policy: ActorCriticPolicy) -> dict[str, np.ndarray]:
    """The policy's state as numpy arrays viewing its tensors (sent to the workers, pickled
    before the next update can change them, without torch's shared-memory file handles)."""
    return {k: v.detach().cpu().numpy() for k, v in policy.state_dict().items()}


def sharded_base(env: Any) -> ShardedVecEnv | None:
    """The :class:`ShardedVecEnv` under ``env`` if every wrapper on the way leaves the actions
    alone (its ``step_async`` is ``VecEnvWrapper``'s: ``VecNormalize``, ``VecMonitor``), else
    None."""
    while isinstance(env, VecEnvWrapper):
        if type(env).step_async is not VecEnvWrapper.step_async:
            return None
        env = env.venv
    return env if isinstance(env, ShardedVecEnv) else None


def why_not_sharded(algo: Any, env: Any) -> str | None:
    """None where ``algo`` can roll out with its policy acting in ``env``'s shards, else the
    reason it cannot."""
    base = sharded_base(env)
    if base is None or base.shards < 2:
        return (
            "the VecEnv is not a ShardedVecEnv of several shards (under wrappers that leave "
            "the actions alone)"
        )
    return why_policy_stays_home(algo)


def why_policy_stays_home(algo: Any) -> str | None:
    """None where ``algo``'s rollout samples are the policy's own diagonal Gaussian ones
    (so they can be drawn in the shards), else the reason they are not."""
    from sb3_synagent.algos.base import HookedOnPolicy

    if not isinstance(algo, HookedOnPolicy):
        return f"{type(algo).__name__} rolls out with SB3's own loop"
    if algo.policy.device.type != "cpu":
        return f"the policy is on {algo.policy.device}; its copies in the shards would be too"
    if type(algo).rollout_action is not HookedOnPolicy.rollout_action:
        return f"{type(algo).__name__} chooses the executed actions itself (rollout_action)"
    if algo.policy_noise_shapes():
        return f"{type(algo.policy).__name__} keeps its sampling noise in the rollout buffer"
    if algo.use_sde:
        return "gSDE draws its noise per sampling interval"
    if not isinstance(algo.action_space, spaces.Box) or algo.policy.squash_output:
        return "only unsquashed Box actions are sampled as mean + noise * std"
    if not isinstance(algo.policy.action_dist, DiagGaussianDistribution):
        return f"{type(algo.policy.action_dist).__name__} is not a diagonal Gaussian"
    if isinstance(algo.policy, NoisePolicy):
        return f"{type(algo.policy).__name__} computes its own distribution"
    return None


class ShardedRollout:
    """The calling process's side: sends the policy to the workers once, its weights before
    every rollout, and steps the VecEnv with the policy acting in every shard."""

    def __init__(self, algo: Any, env: Any):
        self.env = env
        base = sharded_base(env)
        assert base is not None, why_not_sharded(algo, env)
        self.base = base
        box = algo.action_space
        self.shape = (env.num_envs, *box.shape)
        self.dtype = next(algo.policy.parameters()).dtype
        self.local = ShardPolicy(algo.policy, box.low, box.high)
        self._policy = algo.policy
        base.set_actor(self.local)

    def start(self, policy: ActorCriticPolicy) -> None:
        """Before a rollout: the workers get ``policy``'s current weights (the whole policy
        again if the algorithm's policy object was replaced)."""
        if policy is not self._policy:
            self.local.policy = self._policy = policy
            self.base.set_actor(self.local)
        self.base.load_actor(weights_of(policy))

    def step(self, last_obs: dict[str, np.ndarray]):
        """One VecEnv step with the policy seeing ``last_obs`` (normalised where the VecEnv
        is): ``(actions, clipped, values, log_prob)`` as the loop's rollout names them (values
        and log-probabilities as tensors) and the step's ``(obs, rewards, dones, infos)``."""
        noise = th.empty(self.shape, dtype=self.dtype).normal_()  # as Normal.rsample draws it
        acted = self.base.act_async(last_obs, noise.numpy(), self.local)
        step = self.env.step_wait()  # through the wrappers (normalisation, monitoring)
        values = th.as_tensor(acted["values"])
        log_prob = th.as_tensor(acted["log_prob"])
        return acted["actions"], acted["clipped"], values, log_prob, step
