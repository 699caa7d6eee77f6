import numpy as np
import torch as th
from stable_baselines3 import PPO

from sb3_synagent.callbacks.warmup import CriticWarmup
from sb3_synagent.policies.transfer import ACTOR, CRITIC


def _snapshot(model, prefixes):
    return {k: v.clone() for k, v in model.policy.state_dict().items() if k.startswith(prefixes)}


def _moved(before, model):
    now = model.policy.state_dict()
    return {k: not th.equal(v, now[k]) for k, v in before.items()}


class _Spy(CriticWarmup):
    """Records which parameters each update changed."""

    def __init__(self, steps):
        super().__init__(steps)
        self.updates = []

    def _on_rollout_end(self):
        super()._on_rollout_end()
        self._before = (_snapshot(self.model, ACTOR), _snapshot(self.model, CRITIC))

    def _on_rollout_start(self):
        if hasattr(self, "_before"):
            actor, critic = (_moved(b, self.model) for b in self._before)
            self.updates.append((any(actor.values()), any(critic.values())))


def test_actor_frozen_until_the_warmup_steps_then_trained():
    model = PPO(
        "MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32, n_epochs=2, seed=0, device="cpu"
    )
    spy = _Spy(steps=128)  # the updates after rollouts ending at 64 and 128 are critic-only
    model.learn(64 * 4, callback=spy)
    assert spy.updates == [(False, True), (False, True), (True, True)]  # 4th: no next rollout
    assert all(p.requires_grad for p in model.policy.parameters())


def test_a_resumed_run_freezes_only_what_is_left():
    model = PPO(
        "MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32, n_epochs=2, seed=0, device="cpu"
    )
    model.learn(128)
    spy = _Spy(steps=192)  # continuing at 128 steps: only the update after 192 is frozen
    model.learn(64 * 3, callback=spy, reset_num_timesteps=False)
    assert spy.updates == [(False, True), (True, True)]
    assert np.isfinite(model.policy.log_std.detach().numpy()).all()
