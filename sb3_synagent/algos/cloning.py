"""Behaviour cloning of an SB3 actor: its mean action regressed onto given actions.

Starts a policy with absolute PD targets where a residual one starts with a zero action: at
open-loop PD tracking of the reference (``reference_samples`` pairs the states that tracking
visits with its actions). Tracking perturbed by action noise (DART) widens those states: cloned
from noise-free tracking alone, the actor was off by 0.0027 rad on the states it was fitted on
but by 0.24 rad on its own rollouts with 0.02 rad of noise; from 0, 0.02 and 0.05 rad noise
alike, by 0.0018 rad there. The same regression is the core of distilling a teacher.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import VecEnv

from sb3_synagent.policies.transfer import ACTOR


def reference_samples(
    venv: VecEnv, n: int, noise: float = 0.0, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` (observation, action) pairs of open-loop PD tracking of the reference, from the
    environments' own starts (their random starts when on), episodes restarting as they end.
    With ``noise``, the actions stepped are the reference's plus Gaussian noise of that many
    radians of PD target on every joint; the pairs keep the noise-free reference action.

    :param venv: a VecEnv whose environments have ``reference_action()`` and
        ``action_radians()`` (un-normalised: pass a ``VecNormalize``'s ``venv``)"""
    if n < 1:
        raise ValueError(f"need at least one sample, got {n}")
    if noise < 0:
        raise ValueError(f"noise must be >= 0 radians, got {noise}")
    rng = np.random.default_rng(seed)
    scale = noise / np.stack(venv.env_method("action_radians")).reshape(venv.num_envs, -1)
    obs_rows: list[np.ndarray] = []
    act_rows: list[np.ndarray] = []
    obs = venv.reset()
    while len(obs_rows) * venv.num_envs < n:
        actions = np.stack(venv.env_method("reference_action")).astype(np.float32)
        obs_rows.append(np.asarray(obs, np.float32))
        act_rows.append(actions)
        stepped = actions + scale * rng.standard_normal(actions.shape) if noise else actions
        obs, _, _, _ = venv.step(stepped.astype(np.float32))
    return np.concatenate(obs_rows)[:n], np.concatenate(act_rows)[:n]


def fit_actor(
    policy: ActorCriticPolicy,
    obs: np.ndarray,
    actions: np.ndarray,
    epochs: int,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    seed: int = 0,
) -> list[float]:
    """Regress the actor's mean action onto ``actions`` (mean squared error, a fresh Adam so
    the policy's own optimiser state is untouched); the critic and ``log_std`` stay as they
    are. Returns each epoch's mean loss."""
    if len(obs) != len(actions):
        raise ValueError(f"{len(obs)} observations but {len(actions)} actions")
    params = [
        p for name, p in policy.named_parameters() if name.startswith(ACTOR) and name != "log_std"
    ]
    optimiser = th.optim.Adam(params, lr=learning_rate)
    x = th.as_tensor(obs, dtype=th.float32, device=policy.device)
    y = th.as_tensor(actions, dtype=th.float32, device=policy.device)
    gen = th.Generator().manual_seed(seed)
    losses = []
    policy.set_training_mode(True)
    for _ in range(epochs):
        order, total = th.randperm(len(x), generator=gen), 0.0
        for start in range(0, len(x), batch_size):
            idx = order[start : start + batch_size]
            mean = policy.get_distribution(x[idx]).distribution.mean  # type: ignore[union-attr]
            loss = th.nn.functional.mse_loss(mean, y[idx])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += loss.item() * len(idx)
        losses.append(total / len(x))
    policy.set_training_mode(False)
    return losses
