import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env

import sb3_synagent.envs  # noqa: F401 - registers the ids
from sb3_synagent.envs import SCENES, scene_config
from sb3_synagent.wrappers import make_selfplay_env


def test_solo_scene_is_a_gymnasium_env_that_passes_sb3s_checker(agent_dataset):
    env = gym.make("SynAgent/SoloImitation-v0", dataset=str(agent_dataset.root), hands="none")
    check_env(env.unwrapped, warn=True)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and "clip" in info
    env.close()


def test_ids_carry_their_stage_defaults_and_refuse_other_agent_counts():
    assert scene_config("SynAgent/DuoImitation-v0", dataset="x").duplicate is True
    assert scene_config("SynAgent/DuoImitation-v0", dataset="x").agent_collisions is False
    assert scene_config("SynAgent/PairImitation-v0", dataset="x").agent_collisions is True
    assert scene_config("SynAgent/PairTrajectory-v0", dataset="x").task == "trajectory"
    with pytest.raises(ValueError, match="pick another id"):
        scene_config("SynAgent/DuoImitation-v0", dataset="x", n_agents=3)
    with pytest.raises(KeyError, match="unknown environment id"):
        scene_config("SynAgent/Nope-v0", dataset="x")
    central = scene_config("SynAgent/PairImitationCentral-v0", dataset="x")
    assert central.agent_collisions is True and central.n_agents == 2
    pair_goal = scene_config("SynAgent/PairGoal-v0", dataset="x")
    assert pair_goal.task == "goal" and pair_goal.agent_collisions is True
    assert scene_config("SynAgent/SoloGoal-v0", dataset="x").n_agents == 1
    assert len(SCENES) == 7


def test_selfplay_factory(agent_dataset):
    vec = make_selfplay_env(
        "SynAgent/DuoImitation-v0", 2, {"dataset": str(agent_dataset.root), "hands": "none"}, seed=3
    )
    obs = vec.reset()
    assert vec.num_envs == 4 and obs["obs"].shape[0] == 4
    again = make_selfplay_env(
        "SynAgent/DuoImitation-v0", 2, {"dataset": str(agent_dataset.root), "hands": "none"}, seed=3
    )
    np.testing.assert_array_equal(again.reset()["obs"], obs["obs"])
    vec.close()
    again.close()
