"""The self-play VecEnv: slots, spaces, scene-level resets, seeding, routing, VecNormalize."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from stable_baselines3.common.vec_env import VecNormalize

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
from sb3_synagent.wrappers.selfplay import SelfPlayVecEnv


def _make(root, max_steps=None):
    return CoopManipulationEnv(
        EnvConfig(
            str(root),
            n_agents=2,
            hands="none",
            duplicate=True,
            action_mode="residual",
            max_episode_steps=max_steps,
        )
    )


@pytest.fixture()
def vec(agent_dataset):
    fn = functools.partial(_make, agent_dataset.root)
    env = SelfPlayVecEnv([fn, fn])
    yield env
    env.close()


def _inside(space, obs, n):
    return all(space.contains({k: v[i] for k, v in obs.items()}) for i in range(n))


def test_slots_spaces_and_ids(vec):
    assert vec.num_envs == 4
    vec.seed(0)
    obs = vec.reset()
    assert (
        obs["obs"].dtype == np.float32
        and obs["obs"].shape == (4,) + vec.observation_space["obs"].shape
    )
    assert _inside(vec.observation_space, obs, 4)
    ids = obs["obs"][:, -2:]
    np.testing.assert_array_equal(ids, [[1, 0], [0, 1], [1, 0], [0, 1]])
    # the state is the scene's: both slots of a scene see the same, their own obs side by side
    np.testing.assert_array_equal(obs["state"][0], obs["state"][1])
    np.testing.assert_allclose(obs["state"][0], obs["obs"][:2, :-2].reshape(-1))
    actions = np.stack([vec.action_space.sample() * 0.0 for _ in range(4)])
    obs, rew, done, infos = vec.step(actions)
    assert rew.shape == (4,) and rew.dtype == np.float32 and done.shape == (4,)
    assert _inside(vec.observation_space, obs, 4) and len(infos) == 4


def test_a_scene_ends_as_a_whole_with_terminal_observations(agent_dataset):
    fn = functools.partial(_make, agent_dataset.root, 3)
    vec = SelfPlayVecEnv([fn], threads=0)
    vec.seed(1)
    vec.reset()
    total = np.zeros(2)
    for _ in range(3):
        obs, rew, done, infos = vec.step(np.zeros((2,) + vec.action_space.shape, np.float32))
        total += rew
    assert done.all()
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert vec.observation_space.contains(info["terminal_observation"])
        assert info["episode"]["l"] == 3
    assert [i["episode"]["r"] for i in infos] == pytest.approx(total.tolist(), rel=1e-5)
    # the returned observation is the reset scene's, not the terminal one
    assert not np.allclose(obs["obs"][0], infos[0]["terminal_observation"]["obs"])
    vec.close()


def test_seeded_runs_repeat_and_threads_change_nothing(agent_dataset):
    fn = functools.partial(_make, agent_dataset.root)
    runs = []
    for threads in (0, 2):
        vec = SelfPlayVecEnv([fn, fn], threads=threads)
        vec.seed(7)
        out = [vec.reset()["obs"]]
        rng = np.random.default_rng(0)
        for _ in range(5):
            a = rng.uniform(-1, 1, (4,) + vec.action_space.shape).astype(np.float32)
            out.append(vec.step(a)[0]["obs"])
        runs.append(np.stack(out))
        vec.close()
    np.testing.assert_array_equal(runs[0], runs[1])


def test_attributes_and_methods_route_to_scenes(vec):
    assert vec.get_attr("clip_names", indices=[0, 3]) == [
        vec.scenes[0].clip_names,
        vec.scenes[1].clip_names,
    ]
    vec.set_attr("marker", 5, indices=[2])
    assert vec.scenes[1].marker == 5 and not hasattr(vec.scenes[0], "marker")
    spaces = vec.env_method("action_space", "agent_0", indices=[1, 2])
    assert spaces[0] is vec.scenes[0].action_space("agent_0")


def test_works_under_vecnormalize_with_obs_keys(vec):
    norm = VecNormalize(vec, norm_obs_keys=["obs"])
    obs = norm.reset()
    assert obs["obs"].shape == (4,) + vec.observation_space["obs"].shape
    obs, _, _, _ = norm.step(np.zeros((4,) + vec.action_space.shape, np.float32))
    assert np.isfinite(obs["obs"]).all() and np.abs(obs["obs"]).max() <= 10.0


def test_reset_options_and_vecmonitor(agent_dataset):
    from stable_baselines3.common.vec_env import VecMonitor

    fn = functools.partial(_make, agent_dataset.root, 2)
    vec = SelfPlayVecEnv([fn, fn])
    name = vec.scenes[0].clip_names[-1]
    vec.set_options({"clip": name, "start": 4})
    vec.reset()
    assert all(i["clip"] == name and i["frame"] == 4 for i in vec.reset_infos)
    mon = VecMonitor(vec)
    mon.reset()
    for _ in range(2):
        _, _, done, infos = mon.step(np.zeros((4,) + vec.action_space.shape, np.float32))
    assert done.all() and all(i["episode"]["l"] == 2 for i in infos)
    mon.close()


def _rollout(root, steps, **vec_kwargs):
    """Observations, rewards, dones and infos of ``steps`` steps of seeded random actions
    (large enough that episodes end by the rules, short time limits for resets too)."""
    fns = [functools.partial(_make, root, max_steps=m) for m in (12, None, 25)]
    env = SelfPlayVecEnv(fns, **vec_kwargs)
    env.seed(3)
    rng = np.random.default_rng(0)
    out = [env.reset()]
    for _ in range(steps):
        act = rng.uniform(-1.5, 1.5, (env.num_envs, *env.action_space.shape))
        out.append(env.step(act.astype(np.float32)))
    env.close()
    return out


def test_batched_path_equals_the_pettingzoo_reference_path(agent_dataset):
    """The array path with its physics on two threads gives, for the same actions, exactly
    the observations, rewards, terminations, terminal observations and episode records of
    the per-scene PettingZoo path."""
    ref = _rollout(agent_dataset.root, 80, batched=False, threads=1)
    fast = _rollout(agent_dataset.root, 80, batched=True, threads=2)
    for key in ("obs", "state"):
        np.testing.assert_array_equal(ref[0][key], fast[0][key])
    ended = set()
    for (o1, r1, d1, i1), (o2, r2, d2, i2) in zip(ref[1:], fast[1:]):
        for key in ("obs", "state"):
            np.testing.assert_array_equal(o1[key], o2[key])
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        assert r1.dtype == r2.dtype == np.float32
        for a, b in zip(i1, i2):
            assert a.keys() == b.keys()
            for key in a:
                if key == "terminal_observation":
                    for part in ("obs", "state"):
                        np.testing.assert_array_equal(a[key][part], b[key][part])
                elif key == "episode":
                    assert (a[key]["r"], a[key]["l"]) == (b[key]["r"], b[key]["l"])
                else:
                    assert a[key] == b[key], key
            if "termination" in a:
                ended.add(a["termination"])
    assert "time_limit" in ended and len(ended) >= 2, ended  # resets by both kinds of end


def test_batched_path_names_a_bad_action(vec):
    vec.reset()
    act = np.zeros((vec.num_envs, *vec.action_space.shape), np.float32)
    act[3, 5] = np.nan
    with pytest.raises(ValueError, match=r"'agent_1'.*not finite at index 5"):
        vec.step(act)


def test_sharded_processes_give_the_reference_paths_steps(agent_dataset):
    """Three scenes in two processes: the same steps as one VecEnv on the PettingZoo path."""
    from sb3_synagent.wrappers.sharded import ShardedVecEnv

    ref = _rollout(agent_dataset.root, 40, batched=False)
    fns = [functools.partial(_make, agent_dataset.root, max_steps=m) for m in (12, None, 25)]
    env = ShardedVecEnv(fns, processes=2)
    try:
        env.seed(3)
        rng = np.random.default_rng(0)
        got = [env.reset()]
        for _ in range(40):
            act = rng.uniform(-1.5, 1.5, (env.num_envs, *env.action_space.shape))
            got.append(env.step(act.astype(np.float32)))
        for key in ("obs", "state"):
            np.testing.assert_array_equal(ref[0][key], got[0][key])
        for (o1, r1, d1, i1), (o2, r2, d2, i2) in zip(ref[1:], got[1:]):
            np.testing.assert_array_equal(o1["obs"], o2["obs"])
            np.testing.assert_array_equal(r1, r2)
            np.testing.assert_array_equal(d1, d2)
            assert [i.get("termination") for i in i1] == [i.get("termination") for i in i2]
        # attributes and methods reach the scenes holding the slots, answers in slot order
        clips = env.get_attr("clip_names")
        assert len(clips) == 6 and clips[0] == clips[5]
        env.env_method("set_clips", clips[0][:1], indices=[4, 5])
        assert [len(c) for c in env.get_attr("clip_names")] == [len(clips[0])] * 4 + [1, 1]
        # a worker's error is raised here, with its message
        act = np.zeros((env.num_envs, *env.action_space.shape), np.float32)
        act[5, 2] = np.inf
        with pytest.raises(ValueError, match=r"'agent_1'.*not finite at index 2"):
            env.step(act)
        # and one of this process's: the workers' answers are still read, the next step works
        act[5, 2], act[0, 4] = 0.0, np.nan
        with pytest.raises(ValueError, match=r"'agent_0'.*not finite at index 4"):
            env.step(act)
        assert [len(c) for c in env.get_attr("clip_names")] == [len(clips[0])] * 4 + [1, 1]
        obs, rewards, *_ = env.step(np.zeros_like(act))
        assert obs["obs"].shape[0] == rewards.shape[0] == env.num_envs
    finally:
        env.close()


def test_a_worker_that_cannot_make_its_scenes_says_why(agent_dataset, tmp_path):
    from sb3_synagent.wrappers.sharded import ShardedVecEnv

    good = functools.partial(_make, agent_dataset.root)
    bad = functools.partial(_make, tmp_path / "no_such_dataset")
    with pytest.raises(FileNotFoundError, match="no_such_dataset"):
        ShardedVecEnv([good, bad], processes=2)


def test_default_physics_threads_follow_the_cores(monkeypatch):
    from sb3_synagent.wrappers import selfplay

    for cores, want in ((1, 1), (2, 2), (16, 2)):
        monkeypatch.setattr(selfplay.os, "sched_getaffinity", lambda _, c=cores: set(range(c)))
        assert selfplay.default_physics_threads() == want
