"""The vecnormalize.npz format: a real VecNormalize's statistics round-trip, bad keys named."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_synagent.common.normstats import (
    DEFAULT_SETTINGS,
    load_stats,
    read_obs_stats,
    read_return_stats,
    read_settings,
    save_stats,
)


class DictEnv(gym.Env):
    observation_space = gym.spaces.Dict(
        {
            "obs": gym.spaces.Box(-9, 9, (3,), np.float32),
            "state": gym.spaces.Box(-9, 9, (2,), np.float32),
        }
    )
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 1.0, False, False, {}


def _norm():
    norm = VecNormalize(DummyVecEnv([DictEnv, DictEnv]), norm_obs_keys=["obs"])
    norm.reset()
    for _ in range(20):
        norm.step(np.zeros((2, 1), np.float32))
    return norm


def test_statistics_round_trip_into_another_vecnormalize(tmp_path):
    a, b = _norm(), _norm()
    save_stats(a, tmp_path / "s.npz")
    load_stats(b, tmp_path / "s.npz")
    np.testing.assert_array_equal(b.obs_rms["obs"].mean, a.obs_rms["obs"].mean)
    np.testing.assert_array_equal(b.obs_rms["obs"].var, a.obs_rms["obs"].var)
    assert b.obs_rms["obs"].count == a.obs_rms["obs"].count == pytest.approx(42.0001)
    mean, var, count = read_return_stats(tmp_path / "s.npz")
    np.testing.assert_array_equal(mean, a.ret_rms.mean)
    with np.load(tmp_path / "s.npz", allow_pickle=False) as z:
        stats = ["ret_mean", "ret_var", "ret_count", "obs_mean__obs", "obs_var__obs"]
        settings = [f"setting__{k}" for k in DEFAULT_SETTINGS]
        assert sorted(z.files) == sorted([*stats, "obs_count__obs", *settings])


def test_a_missing_observation_key_names_the_file_and_the_keys_saved(tmp_path):
    save_stats(_norm(), tmp_path / "s.npz")
    with pytest.raises(KeyError, match=r"s.npz: field 'obs_mean__' missing .*\['obs'\]"):
        read_obs_stats(tmp_path / "s.npz")


def test_the_transform_settings_are_saved_and_a_frozen_policy_normalises_with_them(tmp_path):
    """A run normalised with clip_obs 0.5 and epsilon 0.25 is replayed with those, not with
    VecNormalize's defaults (clip 10, epsilon 1e-8)."""
    from sb3_synagent.policies.frozen import ObsNormalizer

    norm = VecNormalize(
        DummyVecEnv([DictEnv]), norm_obs_keys=["obs"], clip_obs=0.5, epsilon=0.25, gamma=0.9
    )
    norm.reset()
    for _ in range(5):
        norm.step(np.zeros((1, 1), np.float32))
    save_stats(norm, tmp_path / "s.npz")
    settings = read_settings(tmp_path / "s.npz")
    assert (settings["clip_obs"], settings["epsilon"], settings["gamma"]) == (0.5, 0.25, 0.9)
    frozen = ObsNormalizer.load(tmp_path / "s.npz", "obs")
    assert (frozen.clip, frozen.epsilon) == (0.5, 0.25)
    x = np.array([[9.0, -9.0, 0.0]], np.float32)
    np.testing.assert_allclose(frozen(x), norm.normalize_obs({"obs": x, "state": x[:, :2]})["obs"])


def test_a_file_saved_without_settings_reads_as_the_defaults(tmp_path):
    np.savez(tmp_path / "old.npz", ret_mean=np.zeros(()), obs_mean__=np.zeros(2))
    assert read_settings(tmp_path / "old.npz") == DEFAULT_SETTINGS
