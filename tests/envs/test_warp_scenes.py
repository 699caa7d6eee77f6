"""``backend: "warp"``'s scenes (:class:`~sb3_synagent.envs.warp_scenes.WarpScenes`) against the
CPU scene on Warp's CPU device: at 20 reference states set in both, every observation group,
reward factor, contact label and termination equal within float32 tolerance; stepping, the
draws and the refusals."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

pytest.importorskip("mujoco_warp", reason="MuJoCo Warp not installed (pip install '.[gpu]')")

from sb3_synagent.envs import make_scene  # noqa: E402
from sb3_synagent.envs.warp_scenes import WarpScenes  # noqa: E402
from tests.conftest import WARP_DEVICE  # noqa: E402

pytestmark = pytest.mark.slow  # compiles MuJoCo Warp's kernels (cached after the first run)
ATOL = 1e-4  # float32 physics state (1e-5 m) through the terms

TASKS = {
    "SynAgent/PairImitation-v0": {},
    "SynAgent/PairTrajectory-v0": {
        "teacher_obs_terms": "imitation",
        "condition_terms": ["trajectory"],
        "trajectory_horizon": 4,
        "trajectory_stride": 3,
    },
}


@pytest.fixture(scope="module", params=list(TASKS))
def both(request, agent_dataset):
    clips = [e.name for e in agent_dataset.clips if e.n_agents == 2]
    kwargs = {"dataset": str(agent_dataset.root), "clips": clips, "hands": "none"}
    env = make_scene(request.param, **kwargs, **TASKS[request.param])
    batch = WarpScenes(make_scene(request.param, **kwargs, **TASKS[request.param]), 20, WARP_DEVICE)
    yield env, batch
    env.close()


def _picks(env, n: int):
    rng = np.random.default_rng(3)
    return [(0, int(t)) for t in rng.integers(0, env.ref.n_steps - 1, n)]


def test_twenty_set_states_give_the_cpu_scenes_terms(both):
    _same_terms_at_set_states(*both)


@pytest.fixture(scope="module")
def real_retargeted(real_dataset, tmp_path_factory):
    """A real OMOMO carry (../shared; skipped without it) cut around its lift and retargeted
    onto the agent without fingers, as two agents (the clip duplicated)."""
    import shutil

    from sb3_synagent.motion.dataset import Dataset
    from sb3_synagent.motion.excerpt import lift_onset
    from sb3_synagent.retarget.batch import retarget_dataset
    from sb3_synagent.retarget.pipeline import RetargetConfig

    tmp = tmp_path_factory.mktemp("real_warp")
    ds = Dataset.create(tmp / "cut")
    clip = real_dataset.clip("sub8_largebox_000")
    shutil.copytree(real_dataset.root / "objects" / clip.object_name,
                    ds.root / "objects" / clip.object_name)  # fmt: skip
    ds.add_object(clip.object_name, real_dataset.objects[clip.object_name])
    onset = lift_onset(clip) or clip.n_frames // 2
    ds.add_clip(clip.frames(max(onset - 40, 0), min(onset + 50, clip.n_frames)))
    ds.save()
    retarget_dataset(ds.root, tmp / "agent", None, RetargetConfig(hands="none"), progress=False)
    kwargs = {"dataset": str(tmp / "agent"), "hands": "none"}
    env = make_scene("SynAgent/DuoImitation-v0", **kwargs)
    yield env, WarpScenes(make_scene("SynAgent/DuoImitation-v0", **kwargs), 20, WARP_DEVICE)
    env.close()


@pytest.mark.shared_data
def test_twenty_states_of_a_real_retargeted_carry_give_the_cpu_scenes_terms(real_retargeted):
    _same_terms_at_set_states(*real_retargeted)


def _same_terms_at_set_states(env, batch):
    picks = _picks(env, 20)
    clip = th.tensor([c for c, _ in picks])
    start = th.tensor([t for _, t in picks])
    batch.reset(clip=clip, start=start)
    obs, teacher, condition, ctx, contact, forces, state = batch.observe()
    rewards, factors, names = batch.rewards(ctx, contact, forces, state)
    code = batch.terminations(ctx, contact, state)
    touching = 0
    for k, (c, t) in enumerate(picks):
        env.reset(options={"clip": env.clip_names[c], "start": t})
        want_obs, want_rewards, want_factors, reason = env.evaluate()
        _, _, want_contact, want_forces = env._observe_state(env.reader.read())
        touching += int(want_contact.sum())
        assert np.array_equal(contact[k].cpu().numpy(), want_contact), k
        assert np.allclose(forces[k].cpu().numpy(), want_forces, rtol=1e-3, atol=1e-2), k
        for name, (a, b) in env.obs_layout().items():
            got = obs[k, :, a:b].double().cpu().numpy()
            assert np.allclose(got, want_obs[:, a:b], atol=ATOL), (k, name)
        if teacher is not None:
            assert np.allclose(teacher[k].cpu().numpy(), env.teacher_observation(), atol=ATOL)
        if condition is not None:
            assert np.allclose(condition[k].cpu().numpy(), env.condition_observation(), atol=ATOL)
        assert np.allclose(rewards[k].cpu().numpy(), want_rewards, rtol=1e-4, atol=1e-6)
        for j, name in enumerate(names):
            want = [f[name] for f in want_factors]
            assert np.allclose(factors[k, :, j].cpu().numpy(), want, rtol=1e-3, atol=1e-6), name
        assert (code[k].item() == 0) == (reason is None)
    assert touching > 0, "some states touch the object"


def _lowered(qpos: np.ndarray, scene, metres: float) -> np.ndarray:
    out = qpos.copy()
    for a in scene.agents:
        out[..., a.qpos.start + 2] -= metres
    return out


def test_a_step_equals_the_cpu_scenes_off_the_zero_distance_contacts(both):
    """The reference states stand the feet at exactly zero distance from the floor, where
    float32 and float64 decide differently whether a contact acts (one step then differs by up
    to 0.5 rad/s in a leg); with the agents 1 mm lower in both, one step under reference PD
    gives the CPU scene's observations, rewards and ends within 1e-3."""
    env, batch = both
    picks = _picks(env, 20)
    batch.reset(clip=th.tensor([c for c, _ in picks]), start=th.tensor([t for _, t in picks]))
    q = _lowered(batch.worlds.numpy("qpos"), env.scene, 1e-3)
    batch.worlds.set_state(np.arange(len(picks)), q, batch.worlds.numpy("qvel"))
    actions, results = [], []
    for k, (c, t) in enumerate(picks):
        env.reset(options={"clip": env.clip_names[c], "start": t})
        d = env.scene.data
        d.qpos[:] = q[k].astype(np.float64)
        d.qvel[:] = d.qvel.astype(np.float32)
        env.scene.forward()
        actions.append(env.reference_action())
        results.append(env.step_array(actions[-1]))
    step = batch.step(th.as_tensor(np.stack(actions)))
    for k, result in enumerate(results):
        assert np.allclose(step.obs[k].cpu().numpy(), result.obs, atol=1e-3), k
        assert np.allclose(step.rewards[k].cpu().numpy(), result.rewards, rtol=1e-2, atol=1e-4), k
        assert bool(step.done[k]) == (result.terminated or result.truncated), k
    assert batch.t.tolist() == [min(t + 1, env.ref.n_steps - 1) for _, t in picks]


def test_draws_follow_the_pool_and_the_start_rule(both):
    env, batch = both
    clip, start = batch.draw(2000)
    assert set(clip.tolist()) <= set(range(len(batch.bank.clips)))
    zero = (start == 0).float().mean().item()
    p = env.config.start_at_zero_prob if env.config.random_start else 1.0
    assert abs(zero - p) < 0.05 or (p == 1.0 and zero == 1.0)
    assert (start <= batch.bank.lengths[clip] - 1 - env.config.min_remaining_steps).all()
    with pytest.raises(ValueError, match="not one of this batch's clips"):
        batch.set_clips(["no_such_clip"])


def test_the_goal_task_is_refused_naming_the_backend(agent_dataset):
    clips = [e.name for e in agent_dataset.clips if e.n_agents == 2]
    goal = make_scene("SynAgent/PairGoal-v0", dataset=str(agent_dataset.root), clips=clips)
    with pytest.raises(ValueError, match="goal task is not batched"):
        WarpScenes(goal, 2, WARP_DEVICE)
