"""Scenes stepped by SB3's own VecEnvs give the self-play VecEnv's slots, step for step."""

from __future__ import annotations

import functools

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
from sb3_synagent.wrappers.scene_gym import SceneGymEnv, SlotsVecEnv
from sb3_synagent.wrappers.selfplay import SelfPlayVecEnv


def _make(root):
    return CoopManipulationEnv(
        EnvConfig(
            str(root), n_agents=2, duplicate=True, action_mode="residual", max_episode_steps=12
        )
    )


def test_dummy_vecenv_of_scenes_matches_selfplay(agent_dataset):
    fn = functools.partial(_make, agent_dataset.root)
    ours = SelfPlayVecEnv([fn])
    theirs = SlotsVecEnv(DummyVecEnv([functools.partial(SceneGymEnv, fn)]))
    assert theirs.num_envs == ours.num_envs == 2
    assert theirs.observation_space["obs"].shape == ours.observation_space["obs"].shape
    for v in (ours, theirs):
        v.seed(5)
    a, b = ours.reset(), theirs.reset()
    for key in ("obs", "state"):
        np.testing.assert_allclose(a[key], b[key], atol=1e-6)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(30):
        act = rng.uniform(-0.3, 0.3, (2,) + ours.action_space.shape).astype(np.float32)
        (oa, ra, da, ia), (ob, rb, db, ib) = ours.step(act), theirs.step(act)
        for key in ("obs", "state"):
            np.testing.assert_allclose(oa[key], ob[key], atol=1e-6)
        np.testing.assert_allclose(ra, rb, atol=1e-6)
        np.testing.assert_array_equal(da, db)
        if da[0]:
            ended += 1
            for x, y in zip(ia, ib):
                assert x["episode"]["l"] == y["episode"]["l"]
                assert (
                    x["episode"]["r"] == np.float32(y["episode"]["r"])
                    or abs(x["episode"]["r"] - y["episode"]["r"]) < 1e-5
                )
                assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
                np.testing.assert_allclose(
                    x["terminal_observation"]["obs"], y["terminal_observation"]["obs"], atol=1e-6
                )
    assert ended >= 2
    assert theirs.env_method("set_clips", [agent_dataset.names()[0]]) == [None, None]
    assert theirs.get_attr("clip_names") == [[agent_dataset.names()[0]]] * 2
    theirs.set_attr("clip_names", agent_dataset.names()[:2], indices=[1])
    assert theirs.get_attr("clip_names", indices=[0]) == [agent_dataset.names()[:2]]
    ours.close()
    theirs.close()
