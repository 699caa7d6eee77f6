"""Critic warm-up: the first updates of a run train the critic only, the actor frozen.

A warm-started or distilled actor meets a critic that knows nothing, whose first advantages are
noise. Holding the actor (its layers and ``log_std``) still until the critic has seen a few
rollouts of it keeps those updates off the actor. What it did and did not do on the tiny
Stage I runs is in ``docs/results/log/stage1.md``.
"""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback

from sb3_synagent.policies.transfer import ACTOR


class CriticWarmup(BaseCallback):
    """Freeze the actor for every update whose rollout ends at or before ``steps`` environment
    steps (counted by the model, so a resumed run freezes only what is left of them)."""

    def __init__(self, steps: int, verbose: int = 0):
        super().__init__(verbose)
        if steps < 0:
            raise ValueError(f"CriticWarmup needs steps >= 0, got {steps}")
        self.steps = steps

    def _actor(self):
        return [p for name, p in self.model.policy.named_parameters() if name.startswith(ACTOR)]

    def _on_rollout_end(self) -> None:
        frozen = self.model.num_timesteps <= self.steps
        for p in self._actor():
            p.requires_grad_(not frozen)
        self.logger.record("train/actor_frozen", float(frozen))

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        for p in self._actor():
            p.requires_grad_(True)
