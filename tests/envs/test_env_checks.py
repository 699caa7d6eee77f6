"""The environment refuses bad input and a seed fixes an episode exactly (the env checkers)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig


def _env(ds, **kw):
    return CoopManipulationEnv(EnvConfig(str(ds.root), **kw))


@pytest.mark.parametrize(
    "action, message",
    [
        (np.full(63, np.nan), r"'agent_1' \(shape \(63,\)\) is not finite at index 0"),
        (np.r_[np.zeros(40), np.inf, np.zeros(22)], "not finite at index 40: inf"),
        (np.zeros(1), r"'agent_1' has shape \(1,\), expected \(63,\)"),
        (np.zeros((2, 63)), r"has shape \(2, 63\), expected \(63,\)"),
    ],
)
def test_step_rejects_bad_actions_naming_agent_shape_and_index(agent_dataset, action, message):
    env = _env(agent_dataset, n_agents=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step({"agent_0": np.zeros(63), "agent_1": action})
    with pytest.raises(ValueError, match="no action for 'agent_1'"):
        env.step({"agent_0": np.zeros(63)})


@pytest.fixture(scope="module")
def carry_dataset(tmp_path_factory):
    """Two-second carries (the object held from the first frame): contacts from the start,
    where state left over from an earlier episode changes the next step."""
    from sb3_synagent.motion.excerpt import excerpt_dataset
    from sb3_synagent.motion.synthetic import synthesize

    tmp = tmp_path_factory.mktemp("carry")
    full = synthesize(
        tmp / "full",
        seed=0,
        subjects=["agent"],
        solo_objects=["woodchair", "suitcase", "monitor"],
        solo_per_subject=3,
        pairs=0,
    )
    return excerpt_dataset(full.root, tmp / "carry", 2.0, lead=-1.5)[0]


def test_a_seed_fixes_the_episode_even_after_other_episodes(carry_dataset):
    """Gymnasium's check, by hand: the same seed and actions give bit-identical steps on a
    fresh env and on one that has just run (contacts, the solver's warm start)."""
    env = _env(carry_dataset, n_agents=1)
    fresh = _env(carry_dataset, n_agents=1)
    rng = np.random.default_rng(123)
    acts = [{"agent_0": rng.uniform(-1, 1, 63)} for _ in range(5)]
    env.reset(seed=123)
    for act in acts:
        env.step(act)
    for e in (env, fresh):
        e.reset(seed=123)
    for act in acts:
        a, b = env.step(act), fresh.step(act)
        assert a[1] == b[1]  # rewards bit-identical
        np.testing.assert_array_equal(a[0]["agent_0"], b[0]["agent_0"])
        if not env.agents:
            break


def test_gymnasium_and_sb3_env_checkers_pass_on_the_one_agent_env(carry_dataset):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    import sb3_synagent.envs  # noqa: F401 - registers the ids

    env = gym.make("SynAgent/SoloImitation-v0", dataset=str(carry_dataset.root))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # unbounded observations: by design
        check_env(env.unwrapped, skip_render_check=True)  # its determinism check asserts
    sb3_check_env(env.unwrapped, warn=True)


def test_clips_without_fingers_are_refused_at_construction(agent_dataset, tmp_path):
    from sb3_synagent.motion.dataset import Dataset

    ds = Dataset.create(tmp_path / "nohands")
    clip = next(agent_dataset.iter_clips())
    keep = [
        i
        for i, n in enumerate(clip.agents[0].body_names)
        if "Index" not in n
        and "Middle" not in n
        and "Pinky" not in n
        and "Ring" not in n
        and "Thumb" not in n
    ]
    agents = [
        a.__class__(
            tuple(a.body_names[i] for i in keep),
            a.body_pos[:, keep],
            a.body_quat[:, keep],
            a.contact[:, keep],
            None,
            a.skeleton,
            a.shape,
        )
        for a in clip.agents
    ]
    ds.add_object(clip.object_name, agent_dataset.objects[clip.object_name])
    ds.add_clip(clip.with_agents(agents))
    ds.save()
    with pytest.raises(ValueError, match=r"has no 'L_Index1' body .* hands='none'.*--hands full"):
        CoopManipulationEnv(EnvConfig(str(ds.root), n_agents=clip.n_agents, hands="full"))


@pytest.mark.parametrize(
    "values, message",
    [
        ({"task": "imitaton"}, r"field 'task' = 'imitaton'.*'imitation', 'trajectory' or 'goal'"),
        ({"action_mode": "Residual"}, r"field 'action_mode' = 'Residual'"),
        ({"substeps": "four"}, r"field 'substeps' = 'four'"),
        ({"start_at_zero_prob": 1.5}, r"field 'start_at_zero_prob' = 1.5.*<= 1"),
        ({"reward": {"deviation": {"bodypos": 1.0}}}, r"'reward.deviation.bodypos' is not"),
        ({"termination": {"root_heigh": 0.2}}, r"'termination.root_heigh' is unknown"),
    ],
)
def test_every_env_value_is_checked_against_its_type(values, message):
    with pytest.raises(ValueError, match=message) as err:
        EnvConfig.from_dict({"dataset": "x", **values}, "my.yml")
    assert str(err.value).startswith("my.yml: ")


def test_a_partial_reward_override_keeps_the_other_weights_and_numbers_are_numbers():
    c = EnvConfig.from_dict(
        {"dataset": "x", "reward": {"deviation": {"body_pos": "1e1"}}, "residual_scale": "2.5e-1"},
        "my.yml",
    )
    assert c.reward.deviation["body_pos"] == 10.0 and c.reward.deviation["ig"] == 20.0
    assert c.residual_scale == 0.25


def test_the_centralised_env_joins_both_agents_and_passes_the_checkers(agent_dataset):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    import sb3_synagent.envs  # noqa: F401 - registers the ids

    env = gym.make("SynAgent/PairImitationCentral-v0", dataset=str(agent_dataset.root))
    scene = env.unwrapped.scene
    one_obs = scene.observation_space("agent_0").shape[0]
    one_act = scene.action_space("agent_0").shape[0]
    assert env.observation_space.shape == (2 * one_obs,)
    assert env.action_space.shape == (2 * one_act,)
    obs, _ = env.reset(seed=0)
    own = scene._last_obs  # (2, D): the scene's own observations, in agent order
    np.testing.assert_array_equal(obs, np.concatenate(own).astype(np.float32))
    # the joint action's halves reach agent 0 and agent 1
    act = np.zeros(2 * one_act, np.float32)
    act[one_act:] = 0.5
    seen = {}
    step = scene.step
    scene.step = lambda acts: (seen.update(acts), step(acts))[1]
    _, reward, *_ = env.step(act)
    scene.step = step
    np.testing.assert_array_equal(seen["agent_0"], 0.0)
    np.testing.assert_array_equal(seen["agent_1"], 0.5)
    assert np.isfinite(reward)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)
