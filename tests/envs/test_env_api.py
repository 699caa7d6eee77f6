import warnings

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig


def _env(ds, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CoopManipulationEnv(EnvConfig(str(ds.root), **kw))


@pytest.mark.parametrize(
    "kw",
    [
        dict(n_agents=1),
        dict(n_agents=2),  # the two-person clip
        dict(n_agents=2, duplicate=True, duplicate_offset=0.3),  # solo clips duplicated
        dict(n_agents=2, hands="full", task="trajectory"),
    ],
    ids=["solo", "pair", "duplicated", "trajectory-full-hands"],
)
def test_pettingzoo_api_and_seeding_on_synthetic_data(agent_dataset, kw):
    parallel_api_test(_env(agent_dataset, **kw), num_cycles=40)
    parallel_seed_test(lambda: _env(agent_dataset, **kw), num_cycles=20)


@pytest.mark.shared_data
@pytest.mark.parametrize("n", [1, 2])
def test_pettingzoo_api_and_seeding_on_real_omomo_clips(real_dataset, n):
    kw = dict(n_agents=n, duplicate=n > 1, transfer="direct")
    parallel_api_test(_env(real_dataset, **kw), num_cycles=40)
    parallel_seed_test(lambda: _env(real_dataset, **kw), num_cycles=20)


def test_spaces_state_and_info(agent_dataset):
    env = _env(agent_dataset, n_agents=2)
    obs, infos = env.reset(seed=3)
    assert env.observation_space("agent_0") is env.observation_space("agent_0")
    assert obs["agent_0"].shape == env.observation_space("agent_0").shape
    assert obs["agent_0"].dtype == np.float32
    assert env.state().shape == env.state_space.shape
    assert env.action_space("agent_1").shape == (63,)
    _, rewards, *_, infos = env.step({a: np.zeros(63, np.float32) for a in env.agents})
    info = infos["agent_0"]
    for k in ("reward/imitation", "reward/contact", "reward/energy", "dev/body_pos", "dev/ig"):
        assert k in info
    product = info["reward/imitation"] * info["reward/contact"] * info["reward/energy"]
    assert rewards["agent_0"] == pytest.approx(product)


def test_clips_for_another_body_need_retargeting_or_direct_transfer(synth_dataset):
    with pytest.raises(ValueError, match="retarget it"):
        CoopManipulationEnv(EnvConfig(str(synth_dataset.root), n_agents=1))
    with pytest.warns(UserWarning, match="transfer='direct'"):
        CoopManipulationEnv(EnvConfig(str(synth_dataset.root), n_agents=1, transfer="direct"))


def test_unknown_option_and_missing_clips_are_named(agent_dataset):
    with pytest.raises(ValueError, match="my.yml: field 'speed' is unknown"):
        EnvConfig.from_dict({"dataset": "x", "speed": 2}, "my.yml")
    with pytest.raises(KeyError, match="nope"):
        _env(agent_dataset, clips=("nope",))
    with pytest.raises(ValueError, match="duplicate=True"):
        _env(agent_dataset, n_agents=3)


def test_action_modes_map_zero_as_documented(agent_dataset):
    for mode in ("absolute", "residual"):
        env = _env(agent_dataset, n_agents=1, action_mode=mode)
        env.reset(seed=0, options={"start": 0})
        env.step({"agent_0": np.zeros(63, np.float32)})
        slot = env.scene.agents[0]
        ctrl = env.scene.data.ctrl[slot.ctrl]
        want = (
            0.5 * (slot.ctrl_low + slot.ctrl_high)
            if mode == "absolute"
            else env.ref.joint_angles[1, 0]
        )
        np.testing.assert_allclose(ctrl, want)


@pytest.mark.parametrize(
    "kw",
    [
        {"action_mode": "absolute"},
        {"action_mode": "residual"},
        {"action_mode": "absolute", "absolute_scale": 0.25},
    ],
    ids=["absolute", "residual", "absolute_scaled"],
)
def test_reference_action_sets_the_next_reference_angles(agent_dataset, kw):
    env = _env(agent_dataset, n_agents=1, **kw)
    env.reset(seed=0, options={"start": 0})
    slot = env.scene.agents[0]
    want = np.clip(env.ref.joint_angles[1, 0], slot.ctrl_low, slot.ctrl_high)
    act = env.reference_action()[0]
    assert env.action_space("agent_0").contains(act)
    env.step({"agent_0": act})
    np.testing.assert_allclose(env.scene.data.ctrl[slot.ctrl], want, atol=1e-5)
    radians = env.action_radians()[0]
    if kw.get("absolute_scale"):  # one unit is 0.25 rad everywhere; bounds reach each range
        np.testing.assert_allclose(radians, 0.25)
        space = env.action_space("agent_0")
        np.testing.assert_allclose(space.high, (slot.ctrl_high - slot.ctrl_low) / 0.5, rtol=1e-6)
        np.testing.assert_allclose(space.low, -space.high)
        env.step({"agent_0": space.high + 10.0})  # clipped to the bound: the top of the range
        np.testing.assert_allclose(env.scene.data.ctrl[slot.ctrl], slot.ctrl_high, atol=1e-5)


def test_absolute_scale_must_be_positive(agent_dataset):
    with pytest.raises(ValueError, match="absolute_scale"):
        _env(agent_dataset, n_agents=1, absolute_scale=0.0)


def test_simulator_blow_up_ends_the_episode_with_a_flag(agent_dataset):
    env = _env(agent_dataset, n_agents=1)
    env.reset(seed=0)
    env.scene.data.qvel[:] = 1e12  # a state no integrator survives
    obs, rewards, terms, truncs, infos = env.step({"agent_0": np.zeros(63, np.float32)})
    assert terms["agent_0"] and infos["agent_0"]["unstable"]
    assert infos["agent_0"]["termination"] == "unstable" and rewards["agent_0"] == 0.0
    assert np.all(np.isfinite(obs["agent_0"])) and env.agents == []


def test_trajectory_task_sees_no_agent_reference(agent_dataset):
    imit = _env(agent_dataset, n_agents=1)
    traj = _env(agent_dataset, n_agents=1, task="trajectory", trajectory_horizon=5)
    assert "ref_body_pos" in imit.obs_names and "ref_body_pos" not in traj.obs_names
    assert "trajectory" in traj.obs_names
    traj.reset(seed=0, options={"start": 0})
    _, r, *_, infos = traj.step({"agent_0": np.zeros(63, np.float32)})
    assert set(k for k in infos["agent_0"] if k.startswith("reward/")) == {"reward/trajectory"}


def test_trajectory_stride_sees_every_kth_target_of_the_path(agent_dataset):
    """Stride 3, 4 points: the targets 3, 6, 9, 12 steps ahead, i.e. every third point of
    the 12 a stride-1 observation sees from the same state (the clip's end repeated)."""
    dense = _env(agent_dataset, n_agents=1, task="trajectory", trajectory_horizon=12)
    sparse = _env(
        agent_dataset, n_agents=1, task="trajectory", trajectory_horizon=4, trajectory_stride=3
    )
    clip = max(agent_dataset.clips, key=lambda e: e.n_frames if e.n_agents == 1 else 0).name
    moved = []
    for start in ("middle", "end"):
        got = []
        for env in (dense, sparse):
            env.reset(seed=0, options={"clip": clip, "start": 0})
            n = env.ref.n_steps
            at = n // 2 - 6 if start == "middle" else n - 8  # the end: the last target repeated
            obs, _ = env.reset(seed=0, options={"clip": clip, "start": at})
            a, b = env.obs_layout()["trajectory"]
            got.append(obs["agent_0"][a:b].reshape(-1, 3))
        np.testing.assert_allclose(got[1], got[0][2::3], atol=1e-6)
        moved.append(float(np.abs(got[0][-1] - got[0][0]).max()))
    assert moved[0] > 1e-3  # the object's path moves between the points compared


def test_agent_collisions_switch(agent_dataset):
    def contacts_between_agents(collide: bool) -> int:
        env = _env(agent_dataset, n_agents=2, duplicate=True, agent_collisions=collide)
        solo = next(e.name for e in agent_dataset.clips if e.n_agents == 1)
        env.reset(seed=0, options={"clip": solo, "start": 0})  # twins in the same place
        d, sc = env.scene.data, env.scene
        g1, g2 = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]
        a1, a2 = sc.geom_agent[g1], sc.geom_agent[g2]
        return int(((a1 >= 0) & (a2 >= 0) & (a1 != a2)).sum())

    assert contacts_between_agents(False) == 0
    assert contacts_between_agents(True) > 0


def test_render_gives_rgb_frames_headless(agent_dataset):
    env = CoopManipulationEnv(
        EnvConfig(str(agent_dataset.root), n_agents=1, render_size=(160, 120)),
        render_mode="rgb_array",
    )
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 5
    env.close()


def test_a_residual_teacher_hands_absolute_targets_to_a_student(agent_dataset):
    teacher = _env(agent_dataset, n_agents=1, action_mode="residual")
    rng = np.random.default_rng(0)
    for kw in ({}, {"absolute_scale": 0.25}):
        student = _env(agent_dataset, n_agents=1, action_mode="absolute", **kw)
        for env in (teacher, student):
            env.reset(seed=0, options={"start": 0, "clip": teacher.clip_names[0]})
        act = rng.uniform(-0.5, 0.5, (1, 63)).astype(np.float32)
        targets = teacher.pd_targets(act)
        handed = student.action_for_targets(targets)
        assert student.action_space("agent_0").contains(handed[0])
        np.testing.assert_allclose(student.pd_targets(handed), targets, atol=1e-5)
        teacher.step({"agent_0": act[0]})
        student.step({"agent_0": handed[0]})
        slot = teacher.scene.agents[0]
        np.testing.assert_allclose(
            student.scene.data.ctrl[slot.ctrl], teacher.scene.data.ctrl[slot.ctrl], atol=1e-5
        )
        np.testing.assert_allclose(teacher.scene.data.ctrl[slot.ctrl], targets[0])
