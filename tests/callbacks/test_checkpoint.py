"""A killed run resumes from its last checkpoint: steps, weights, statistics and history."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_synagent.algos import MAPPO
from sb3_synagent.callbacks.checkpoint import (
    ResumableCheckpoint,
    checkpoint_folders,
    resume,
    save_checkpoint,
)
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
    model = MAPPO("MlpPolicy", _env(), n_steps=6, batch_size=12, n_epochs=1, seed=0, device="cpu")
    model.set_logger(configure(str(tmp_path), ["csv"]))
    with pytest.raises(KeyboardInterrupt):
        model.learn(
            96, callback=CallbackList([ResumableCheckpoint(tmp_path, every=24), Kill(at=60)])
        )
    env = _env()
    fresh = MAPPO("MlpPolicy", env, n_steps=6, batch_size=12, n_epochs=1, seed=1, device="cpu")
    again = resume(fresh, tmp_path)
    assert again.num_timesteps == 48  # the last checkpoint before the kill at 60
    assert (tmp_path / "progress.0.csv").exists()  # the first part's history is kept
    # the statistics are those saved at step 48 (2 envs: 48 / 2 observations per env + reset)
    last = tmp_path / "checkpoints" / "step_000000000048"
    with np.load(last / "vecnormalize.npz") as z:
        assert env.obs_rms.count == pytest.approx(float(z["obs_count__"]))
        np.testing.assert_array_equal(env.ret_rms.var, z["ret_var"])
    assert env.obs_rms.count > 20
    # the weights are the checkpoint's (not the fresh model's own initialisation)
    import torch

    from sb3_synagent.training.runs import read_weights

    saved = read_weights(last / "model.zip")
    for name, value in again.policy.state_dict().items():
        torch.testing.assert_close(value, saved[name])
    again.set_logger(configure(str(tmp_path), ["csv"]))
    again.learn(
        96 - again.num_timesteps,
        reset_num_timesteps=False,
        callback=ResumableCheckpoint(tmp_path, every=24),
    )
    assert again.num_timesteps == 96
    assert (tmp_path / "progress.csv").exists()


def test_resume_without_a_checkpoint_says_so(tmp_path):
    with pytest.raises(FileNotFoundError, match="no complete checkpoint to resume from"):
        resume(MAPPO("MlpPolicy", _env(), n_steps=6, batch_size=12, device="cpu"), tmp_path)


def _trained(tmp_path, steps=24):
    model = MAPPO("MlpPolicy", _env(), n_steps=6, batch_size=12, n_epochs=1, seed=0, device="cpu")
    model.set_logger(configure(str(tmp_path / "log"), ["csv"]))
    model.learn(steps)
    return model


@pytest.mark.parametrize(
    "part", ["model.zip", "vecnormalize.npz", "state.json", "manifest.json", "rename"]
)
def test_a_kill_at_any_point_of_a_checkpoint_write_leaves_a_resumable_run(tmp_path, part):
    model = _trained(tmp_path)
    first = save_checkpoint(model, tmp_path)  # step 24, complete
    model.learn(24, reset_num_timesteps=False)  # step 48, then killed while saving
    weights = {k: v.clone() for k, v in model.policy.state_dict().items()}
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(model, tmp_path, _fail_after=part)
    fresh = MAPPO("MlpPolicy", _env(), n_steps=6, batch_size=12, n_epochs=1, seed=1, device="cpu")
    if part == "rename":  # the new checkpoint was complete: it is the one resumed
        resume(fresh, tmp_path)
        assert fresh.num_timesteps == 48
        for name, value in fresh.policy.state_dict().items():
            assert (value == weights[name]).all()
    else:  # its write did not finish: the previous complete one, steps and weights together
        resume(fresh, tmp_path)
        assert fresh.num_timesteps == 24
        assert checkpoint_folders(tmp_path) == [first]
    # the killed write left no temporary files behind once resumed
    assert not list((tmp_path / "checkpoints").glob(".*.tmp"))


def test_a_damaged_newest_checkpoint_falls_back_with_a_warning(tmp_path):
    model = _trained(tmp_path)
    save_checkpoint(model, tmp_path)
    model.learn(24, reset_num_timesteps=False)
    newest = save_checkpoint(model, tmp_path)
    with open(newest / "model.zip", "r+b") as f:  # a bit flipped on disk
        f.seek(100)
        byte = f.read(1)
        f.seek(100)
        f.write(bytes([byte[0] ^ 0xFF]))
    fresh = MAPPO("MlpPolicy", _env(), n_steps=6, batch_size=12, device="cpu")
    with pytest.warns(UserWarning, match="do not match manifest.json"):
        resume(fresh, tmp_path)
    assert fresh.num_timesteps == 24


def test_checkpoints_keep_the_newest_two_and_the_users_umask(tmp_path):
    model = _trained(tmp_path)
    for _ in range(3):
        save_checkpoint(model, tmp_path)
        model.learn(12, reset_num_timesteps=False)
    steps = [
        json.loads((f / "state.json").read_text())["num_timesteps"]
        for f in checkpoint_folders(tmp_path)
    ]
    assert steps == [48, 36]
    mask = os.umask(0)
    os.umask(mask)
    for f in checkpoint_folders(tmp_path)[0].iterdir():
        assert f.stat().st_mode & 0o777 == 0o666 & ~mask, f
