"""Our on-policy base: SB3's ``OnPolicyAlgorithm`` with one ``train()`` and small loss hooks.

Every minibatch's loss is ``policy_loss`` (the algorithm's surrogate) ``+ ent_coef *
entropy_loss + vf_coef * value_loss`` plus whatever ``auxiliary_losses`` returns (DAgger's
imitation loss, the cVAE's KL later). The logs keep SB3's PPO names and meanings, so a PPO run
and a MAPPO run read the same: ``train/policy_gradient_loss``, ``train/value_loss`` (before
``vf_coef``), ``train/entropy_loss`` (minus the mean entropy, before ``ent_coef``),
``train/approx_kl``, ``train/clip_fraction``, ``train/loss`` (the total), and each auxiliary
term as ``train/<name>_loss``. MAPPO here, and the distillation algorithms later, override
hooks, never ``train()``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import RolloutBufferSamples
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.common.utils import explained_variance


class HookedOnPolicy(OnPolicyAlgorithm):
    """:param batch_size: minibatch size; ``n_epochs``: passes over each rollout;
    ``normalize_advantage``: per minibatch; ``target_kl``: stop an update early past it;
    ``rollout_threads``: torch threads while collecting rollouts (None: as set). Policy
    inference on a few observations gains nothing from more, and torch's idle threads spin on
    the cores the scenes' physics threads need (measured: a 2-thread physics pool with torch
    on 2 threads ran at 0.74x the loop; with 1 thread in the rollout at 1.2x); the update
    keeps every thread."""

    def __init__(
        self,
        policy,
        env,
        learning_rate: float | Schedule = 3e-4,
        n_steps: int = 2048,
        batch_size: int = 64,
        n_epochs: int = 10,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        max_grad_norm: float = 0.5,
        normalize_advantage: bool = True,
        target_kl: float | None = None,
        rollout_threads: int | None = 1,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device="auto",
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            max_grad_norm=max_grad_norm,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            device=device,
            seed=seed,
            _init_setup_model=False,
            supported_action_spaces=(spaces.Box, spaces.Discrete),
            **kwargs,
        )
        if normalize_advantage and batch_size < 2:
            raise ValueError("batch_size must be at least 2 to normalise advantages")
        self.batch_size = batch_size
        self.n_epochs = n_epochs
        self.normalize_advantage = normalize_advantage
        self.target_kl = target_kl
        if rollout_threads is not None and rollout_threads < 1:
            raise ValueError(f"rollout_threads must be at least 1 or None, got {rollout_threads}")
        self.rollout_threads = rollout_threads
        if _init_setup_model:
            self._setup_model()

    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps) -> bool:
        if self.rollout_threads is None:
            return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)
        before = th.get_num_threads()
        th.set_num_threads(min(self.rollout_threads, before))
        try:
            return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)
        finally:
            th.set_num_threads(before)

    # -- hooks -----------------------------------------------------------------------------
    def policy_loss(
        self,
        batch: RolloutBufferSamples,
        advantages: th.Tensor,
        log_prob: th.Tensor,
        logs: dict[str, list],
    ) -> th.Tensor:
        """The policy surrogate to minimise (default: the plain policy gradient)."""
        return -(advantages * log_prob).mean()

    def value_loss(
        self, batch: RolloutBufferSamples, values: th.Tensor, logs: dict[str, list]
    ) -> th.Tensor:
        """The critic's loss (default: mean squared error to the GAE returns)."""
        return th.nn.functional.mse_loss(batch.returns, values)

    def auxiliary_losses(
        self,
        batch: RolloutBufferSamples,
        out: dict[str, th.Tensor | None],
        logs: dict[str, list],
    ) -> dict[str, th.Tensor]:
        """Extra weighted terms by name (default: none)."""
        return {}

    def begin_update(self) -> None:
        """Called at the start of every ``train()`` (schedules: clip ranges and the like)."""

    # -- the one training loop -------------------------------------------------------------
    def train(self) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        self.begin_update()
        logs: dict[str, list] = {}
        continue_training = True
        for _ in range(self.n_epochs):
            kls = []
            for batch in self.rollout_buffer.get(self.batch_size):
                actions = batch.actions
                if isinstance(self.action_space, spaces.Discrete):
                    actions = actions.long().flatten()
                values, log_prob, entropy = self.policy.evaluate_actions(
                    batch.observations, actions
                )
                values = values.flatten()
                advantages = batch.advantages
                if self.normalize_advantage and len(advantages) > 1:
                    advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
                out = {"values": values, "log_prob": log_prob, "entropy": entropy}
                ent = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
                pg = self.policy_loss(batch, advantages, log_prob, logs)
                vl = self.value_loss(batch, values, logs)
                aux = self.auxiliary_losses(batch, out, logs)
                loss = pg + self.ent_coef * ent + self.vf_coef * vl
                for term in aux.values():
                    loss = loss + term
                named = {
                    "policy_gradient_loss": pg,
                    "value_loss": vl,
                    "entropy_loss": ent,
                    "loss": loss,
                    **{f"{k}_loss": v for k, v in aux.items()},
                }
                for name, term in named.items():
                    logs.setdefault(name, []).append(float(term.detach()))
                with th.no_grad():
                    log_ratio = log_prob - batch.old_log_prob
                    kls.append(float(th.mean((th.exp(log_ratio) - 1) - log_ratio)))
                if self.target_kl is not None and kls[-1] > 1.5 * self.target_kl:
                    continue_training = False
                    break
                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
            logs.setdefault("approx_kl", []).extend(kls)
            self._n_updates += 1
            if not continue_training:
                break
        for name, logged in logs.items():
            if logged:
                self.logger.record(f"train/{name}", float(np.mean(logged)))
        self.logger.record(
            "train/explained_variance",
            float(
                explained_variance(
                    self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten()
                )
            ),
        )
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
