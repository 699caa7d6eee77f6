"""Stage III's observation groups and reward switch: the trajectory student sees no agent
reference, its teachers see the imitation observation of the same state, and the reward task
switches at run time."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
from sb3_synagent.envs.terms import observations as obs_terms
from sb3_synagent.wrappers import SelfPlayVecEnv


def _config(root, **kw) -> EnvConfig:
    base = {"n_agents": 2, "hands": "none", "duplicate": True, "random_start": False}
    return EnvConfig(str(root), **{**base, **kw})


@pytest.fixture
def envs(agent_dataset):
    """A trajectory env with the teacher group and an imitation env, on the same clip."""
    traj = CoopManipulationEnv(
        _config(
            agent_dataset.root,
            task="trajectory",
            teacher_obs_terms="imitation",
            condition_terms=("trajectory",),
        )
    )
    imit = CoopManipulationEnv(_config(agent_dataset.root))
    clip = traj.clip_names[0]
    for env in (traj, imit):
        env.reset(seed=0, options={"clip": clip, "start": 3})
    return traj, imit


def test_the_student_observation_names_no_agent_reference_term(envs):
    traj, _ = envs
    reference_terms = {n for n in obs_terms.OBSERVATION_TERMS if n.startswith(("ref_", "dev_"))}
    assert reference_terms and not reference_terms & set(traj.obs_names)
    assert not reference_terms & set(traj.condition_names)
    assert traj.condition_names == ("trajectory",) and "trajectory" not in traj.obs_names


def test_changing_the_reference_motion_keeps_the_student_observation(envs):
    """The agents' reference moved, the object path kept: the student's observation is the
    same to the bit, the teacher's is not (so the comparison can fail)."""
    traj, _ = envs
    student, *_ = traj.evaluate()
    condition = traj.condition_observation().copy()
    teacher = traj.teacher_observation().copy()
    ref = traj.ref
    traj.ref = dataclasses.replace(
        ref,
        body_pos=ref.body_pos + np.array([0.3, -0.2, 0.05]),
        body_quat=np.roll(ref.body_quat, 1, axis=0),
        body_mat=None if ref.body_mat is None else np.roll(ref.body_mat, 1, axis=0),
        joint_angles=ref.joint_angles + 0.1,
        ig=ref.ig + 0.05,
    )
    moved, *_ = traj.evaluate()
    np.testing.assert_array_equal(moved, student)
    np.testing.assert_array_equal(traj.condition_observation(), condition)
    assert not np.allclose(traj.teacher_observation(), teacher)


def test_the_teacher_group_is_the_imitation_observation_of_the_same_state(envs):
    traj, imit = envs
    want, *_ = imit.evaluate()
    traj.evaluate()
    np.testing.assert_array_equal(traj.teacher_observation(), want)
    assert traj.teacher_obs_dim == imit.observation_space("agent_0").shape[0]


def test_the_reward_task_switches_at_run_time(envs):
    traj, imit = envs
    assert traj.reward_task == "trajectory"
    _, r_traj, f_traj, _ = traj.evaluate()
    assert "reward/trajectory" in f_traj[0]
    traj.set_reward_task("imitation")
    _, r_imit, f_imit, _ = traj.evaluate()
    _, want, _, _ = imit.evaluate()
    np.testing.assert_allclose(r_imit, want, rtol=1e-12)
    assert "reward/imitation" in f_imit[0] and not np.allclose(r_imit, r_traj)
    with pytest.raises(ValueError, match="reward task"):
        traj.set_reward_task("imitaton")


def test_the_condition_group_is_the_trajectory_term_taken_out_of_the_observation(
    agent_dataset, envs
):
    traj, _ = envs
    whole = CoopManipulationEnv(_config(agent_dataset.root, task="trajectory"))
    whole.reset(seed=0, options={"clip": traj.clip_name, "start": 3})
    full, *_ = whole.evaluate()
    obs, *_ = traj.evaluate()
    start, stop = whole.obs_layout()["trajectory"]
    assert stop - start == 3 * traj.config.trajectory_horizon == traj.condition_dim
    np.testing.assert_array_equal(traj.condition_observation(), full[:, start:stop])
    np.testing.assert_array_equal(obs, np.delete(full, np.s_[start:stop], axis=1))
    with pytest.raises(ValueError, match="condition_terms: 'dev_ig'"):
        CoopManipulationEnv(
            _config(agent_dataset.root, task="trajectory", condition_terms=("dev_ig",))
        )


def test_selfplay_slots_carry_the_teacher_group_on_both_paths(agent_dataset):
    config = _config(
        agent_dataset.root,
        task="trajectory",
        teacher_obs_terms="imitation",
        condition_terms=("trajectory",),
        random_start=True,
    )
    make = functools.partial(CoopManipulationEnv, config)
    out = []
    for batched in (True, False):
        vec = SelfPlayVecEnv([make] * 2, threads=1, batched=batched)
        vec.seed(5)
        seen = [vec.reset()]
        rng = np.random.default_rng(0)
        for _ in range(12):
            seen.append(vec.step(rng.uniform(-1, 1, (vec.num_envs, *vec.action_space.shape)))[0])
        out.append(seen)
        assert vec.observation_space["teacher"].shape == seen[0]["teacher"].shape[1:]
        vec.close()
    for a, b in zip(*out):
        for key in ("obs", "state", "teacher", "condition"):
            np.testing.assert_array_equal(a[key], b[key])
    ids = out[0][0]["teacher"][:, -2:]
    np.testing.assert_array_equal(ids, np.tile(np.eye(2), (2, 1)))
