"""Behaviour cloning of an SB3 actor: its mean action regressed onto given actions.

Starts a policy with absolute PD targets where a residual one starts with a zero action: at
open-loop PD tracking of the reference (``reference_samples`` pairs the states that tracking
visits with its actions). The same regression is the core of distilling a teacher.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import VecEnv


def reference_samples(venv: VecEnv, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` (observation, action) pairs of open-loop PD tracking of the reference, from the
    environments' own starts (their random starts when on), episodes restarting as they end.

    :param venv: a VecEnv whose environments have ``reference_action()`` (un-normalised: pass
        a ``VecNormalize``'s ``venv``)"""
    if n < 1:
        raise ValueError(f"need at least one sample, got {n}")
    obs_rows, act_rows = [], []
    obs = venv.reset()
    while len(obs_rows) * venv.num_envs < n:
        actions = np.stack(venv.env_method("reference_action")).astype(np.float32)
        obs_rows.append(np.asarray(obs, np.float32))
        act_rows.append(actions)
        obs, _, _, _ = venv.step(actions)
    return np.concatenate(obs_rows)[:n], np.concatenate(act_rows)[:n]


def fit_actor(policy: ActorCriticPolicy, obs: np.ndarray, actions: np.ndarray, epochs: int,
              batch_size: int = 256, learning_rate: float = 1e-3, seed: int = 0) -> list[float]:
    """Regress the actor's mean action onto ``actions`` (mean squared error, a fresh Adam so
    the policy's own optimiser state is untouched); the critic and ``log_std`` stay as they
    are. Returns each epoch's mean loss."""
    if len(obs) != len(actions):
        raise ValueError(f"{len(obs)} observations but {len(actions)} actions")
    critic = ("value_net", "mlp_extractor.value_net", "log_std")
    params = [p for name, p in policy.named_parameters() if not name.startswith(critic)]
    optimiser = th.optim.Adam(params, lr=learning_rate)
    x = th.as_tensor(obs, dtype=th.float32, device=policy.device)
    y = th.as_tensor(actions, dtype=th.float32, device=policy.device)
    gen = th.Generator().manual_seed(seed)
    losses = []
    policy.set_training_mode(True)
    for _ in range(epochs):
        order, total = th.randperm(len(x), generator=gen), 0.0
        for start in range(0, len(x), batch_size):
            idx = order[start:start + batch_size]
            mean = policy.get_distribution(x[idx]).distribution.mean
            loss = th.nn.functional.mse_loss(mean, y[idx])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += loss.item() * len(idx)
        losses.append(total / len(x))
    policy.set_training_mode(False)
    return losses
