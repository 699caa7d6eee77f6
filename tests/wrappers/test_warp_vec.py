"""The warp backend's self-play VecEnv against :class:`SelfPlayVecEnv` on Warp's CPU device:
the same spaces and slots, and on a scripted action sequence the same episode bookkeeping
(dones, lengths, truncation, infos' keys and labels, the observation after an automatic reset);
the methods the algorithms call; training runs of the Stage I duo and Stage III tasks."""

from __future__ import annotations

import functools

import numpy as np
import pytest

pytest.importorskip("mujoco_warp", reason="MuJoCo Warp not installed (pip install '.[gpu]')")

from sb3_synagent.envs import make_scene  # noqa: E402
from sb3_synagent.wrappers.selfplay import SelfPlayVecEnv  # noqa: E402
from sb3_synagent.wrappers.warp_vec import WarpSelfPlayVecEnv  # noqa: E402
from tests.conftest import WARP_DEVICE  # noqa: E402

pytestmark = pytest.mark.slow  # compiles MuJoCo Warp's kernels (cached after the first run)


def _fn(agent_dataset, **extra):
    clips = [e.name for e in agent_dataset.clips if e.n_agents == 2]
    kwargs = {"dataset": str(agent_dataset.root), "clips": clips, "hands": "none"}
    return functools.partial(make_scene, "SynAgent/PairImitation-v0", **kwargs, **extra)


def test_the_same_slots_and_bookkeeping_as_selfplay(agent_dataset):
    """Every episode from frame 0 of one clip, cut at 4 steps: both envs end the same scenes
    at the same steps with the same labels, and the observation after an automatic reset is
    the CPU one (a set state: 1e-4); terminal observations and returns within the physics'
    difference (feet at zero distance from the floor switch contacts: docs/results/warp.md)."""
    fn = _fn(agent_dataset, random_start=False, max_episode_steps=4)
    cpu, warp = SelfPlayVecEnv([fn] * 3, threads=1), WarpSelfPlayVecEnv(fn, 3, WARP_DEVICE)
    assert warp.observation_space == cpu.observation_space
    assert warp.action_space == cpu.action_space and warp.num_envs == cpu.num_envs == 6
    a, b = cpu.reset(), warp.reset()
    for key in a:
        assert np.allclose(a[key], b[key], atol=1e-4), key
    assert cpu.reset_infos == warp.reset_infos
    rng = np.random.default_rng(0)
    ended = 0
    for step in range(9):
        actions = 0.1 * rng.standard_normal((6,) + cpu.action_space.shape).astype(np.float32)
        oa, ra, da, ia = cpu.step(actions)
        ob, rb, db, ib = warp.step(actions)
        assert np.array_equal(da, db), step
        ended += int(da.sum())
        assert np.abs(ra - rb).max() < 0.3, step  # the physics' difference (see the text)
        for x, y in zip(ia, ib):
            assert set(x) == set(y), step
            for key in ("termination", "clip", "frame", "success", "TimeLimit.truncated"):
                assert x.get(key) == y.get(key), (step, key)
            if "episode" in x:
                assert x["episode"]["l"] == y["episode"]["l"] == 4
                assert abs(x["episode"]["r"] - y["episode"]["r"]) < 1.0
                for key in x["terminal_observation"]:
                    t_a, t_b = x["terminal_observation"][key], y["terminal_observation"][key]
                    assert np.median(np.abs(t_a - t_b)) < 0.1, (step, key)
        if da.any():  # after the automatic reset: a set state again
            for key in oa:
                assert np.allclose(oa[key][da], ob[key][db], atol=1e-4), (step, key)
    assert ended == 12  # every slot's episode ended twice, at the 4th and 8th step
    cpu.close()
    warp.close()


def test_the_methods_the_algorithms_call(agent_dataset):
    fn = _fn(agent_dataset, action_mode="absolute", absolute_scale=0.25)
    warp, env = WarpSelfPlayVecEnv(fn, 2, WARP_DEVICE), fn()
    warp.reset()
    names = warp.get_attr("clip_name")
    assert len(names) == 4 and names[0] == names[1] and set(names) <= set(env.clip_names)
    k = 1
    clip, t = names[2 * k], int(warp.batch.t[k])
    env.reset(options={"clip": clip, "start": t})
    assert np.allclose(warp.env_method("reference_action", indices=[2 * k])[0],
                       env.reference_action(), atol=1e-5)  # fmt: skip
    residual = make_scene("SynAgent/PairImitation-v0", **{**fn.keywords, "action_mode": "residual"})
    conv = residual.action_convention()
    labels = np.full((2, env.action_space("agent_0").shape[0]), 0.3, np.float32)
    got = warp.env_method("convert_actions", labels, conv, indices=[2 * k])[0]
    assert np.allclose(got, env.convert_actions(labels, conv), atol=1e-5)
    warp.env_method("set_reward_task", "trajectory")
    assert warp.get_attr("reward_task") == ["trajectory"] * 4
    with pytest.raises(ValueError):
        warp.env_method("set_reward_task", "no_such_task")
    warp.env_method("set_clips", [names[0]])
    warp.reset()
    assert set(warp.get_attr("clip_name")) == {names[0]}
    with pytest.raises(AttributeError, match="not offered by the warp backend"):
        warp.env_method("render")
    warp.close()


def test_a_seed_repeats_the_draws_and_the_steps(agent_dataset):
    fn = _fn(agent_dataset)
    runs = []
    for _ in range(2):
        vec = WarpSelfPlayVecEnv(fn, 3, WARP_DEVICE)
        vec.seed(7)
        obs = [vec.reset()["obs"]]
        actions = np.full((6,) + vec.action_space.shape, 0.05, np.float32)
        for _ in range(3):
            obs.append(vec.step(actions)[0]["obs"])
        runs.append((vec.get_attr("clip_name"), vec.batch.t.tolist(), np.stack(obs)))
        vec.close()
    assert runs[0][0] == runs[1][0] and runs[0][1] == runs[1][1]
    assert np.array_equal(runs[0][2], runs[1][2])
