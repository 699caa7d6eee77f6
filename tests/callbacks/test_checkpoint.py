"""A killed run resumes from its last checkpoint: steps, weights, statistics and history."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_synagent.algos import MAPPO
from sb3_synagent.callbacks.checkpoint import ResumableCheckpoint, resume
from tests.algos.test_mappo import LastStepReward


class Kill(BaseCallback):
    """Dies (as a kill would: no end-of-training hooks) at a given step."""

    def __init__(self, at: int):
        super().__init__()
        self.at = at

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at:
            raise KeyboardInterrupt("killed")
        return True


def _env():
    return VecNormalize(DummyVecEnv([LastStepReward, LastStepReward]))


def test_killed_run_resumes_from_its_last_checkpoint(tmp_path):
    model = MAPPO("MlpPolicy", _env(), n_steps=6, batch_size=12, n_epochs=1, seed=0,
                  device="cpu")
    model.set_logger(configure(str(tmp_path), ["csv"]))
    with pytest.raises(KeyboardInterrupt):
        model.learn(96, callback=CallbackList([ResumableCheckpoint(tmp_path, every=24),
                                               Kill(at=60)]))
    env = _env()
    fresh = MAPPO("MlpPolicy", env, n_steps=6, batch_size=12, n_epochs=1, seed=1, device="cpu")
    again = resume(fresh, tmp_path)
    assert again.num_timesteps == 48  # the last checkpoint before the kill at 60
    assert (tmp_path / "progress.0.csv").exists()  # the first part's history is kept
    # the statistics are those saved at step 48 (2 envs: 48 / 2 observations per env + reset)
    with np.load(tmp_path / "checkpoints" / "vecnormalize.npz") as z:
        assert env.obs_rms.count == pytest.approx(float(z["obs_count__"]))
        np.testing.assert_array_equal(env.ret_rms.var, z["ret_var"])
    assert env.obs_rms.count > 20
    # the weights are the checkpoint's (not the fresh model's own initialisation)
    import torch
    from sb3_synagent.training.runs import read_weights

    saved = read_weights(tmp_path / "checkpoints" / "last.zip")
    for name, value in again.policy.state_dict().items():
        torch.testing.assert_close(value, saved[name])
    again.set_logger(configure(str(tmp_path), ["csv"]))
    again.learn(96 - again.num_timesteps, reset_num_timesteps=False,
                callback=ResumableCheckpoint(tmp_path, every=24))
    assert again.num_timesteps == 96
    assert (tmp_path / "progress.csv").exists()


def test_resume_without_a_checkpoint_says_so(tmp_path):
    with pytest.raises(FileNotFoundError, match="no checkpoint to resume from"):
        resume(MAPPO("MlpPolicy", _env(), n_steps=6, batch_size=12, device="cpu"), tmp_path)
