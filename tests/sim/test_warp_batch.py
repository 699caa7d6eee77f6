"""The batched MuJoCo Warp worlds (``backend: "warp"``'s physics) against C MuJoCo, on Warp's
CPU device: per-world resets that leave the other worlds bit-identical, and 10 control steps
of reference states under PD tracking within a stated tolerance of C MuJoCo."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco_warp", reason="MuJoCo Warp not installed (pip install '.[gpu]')")

from sb3_synagent.envs import make_scene  # noqa: E402
from sb3_synagent.sim.warp_batch import WarpWorlds  # noqa: E402
from tests.conftest import WARP_DEVICE  # noqa: E402

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
from warp_physics import compare, reference_rollout, starts  # noqa: E402

pytestmark = pytest.mark.slow  # compiles MuJoCo Warp's kernels (cached after the first run)


@pytest.fixture(scope="module")
def pair_env(agent_dataset):
    clips = [e.name for e in agent_dataset.clips if e.n_agents == 2]
    env = make_scene(
        "SynAgent/PairImitation-v0", dataset=str(agent_dataset.root), clips=clips, hands="none"
    )
    yield env
    env.close()


def test_resetting_some_worlds_leaves_the_others_bit_identical(pair_env):
    env = pair_env
    runs = [reference_rollout(env, c, s, 3) for c, s in starts(env, 4, seed=1)]
    q0, v0 = np.stack([r[0] for r in runs]), np.stack([r[1] for r in runs])
    a, b = WarpWorlds(env.scene, 4, WARP_DEVICE), WarpWorlds(env.scene, 4, WARP_DEVICE)
    for w in (a, b):
        w.set_state(np.arange(4), q0, v0)
    for j in range(3):
        for w in (a, b):
            w.set_ctrl(np.stack([r[2][j] for r in runs]))
            w.step(env.config.substeps)
    # b: worlds 1 and 3 put back to their start (by mask); a: untouched
    b.set_state(np.array([False, True, False, True]), q0[[1, 3]], v0[[1, 3]])
    for name in ("qpos", "qvel", "xpos", "ctrl"):
        assert np.array_equal(a.numpy(name)[[0, 2]], b.numpy(name)[[0, 2]]), name
    fresh = WarpWorlds(env.scene, 4, WARP_DEVICE)
    fresh.set_state(np.arange(4), q0, v0)
    fresh.set_ctrl(b.numpy("ctrl"))
    for w in (b, fresh):
        w.step(env.config.substeps)
    for name in ("qpos", "qvel"):  # a reset world steps as a fresh one from that state
        assert np.array_equal(b.numpy(name)[[1, 3]], fresh.numpy(name)[[1, 3]]), name


def test_ten_control_steps_stay_within_the_stated_tolerance_of_c_mujoco(pair_env):
    """Stated tolerance after 10 control steps (30 physics steps) from float32 reference states:
    median body 2 mm, every root 20 mm, every body 50 mm (C MuJoCo moved 1e-7 from the same
    states differs from itself by up to 4 / 8 mm: contacts at zero distance switch)."""
    env = pair_env
    warp, floor = compare(env, starts(env, 6, seed=0), 10, WARP_DEVICE)
    roots = [a.body_ids[0] for a in env.scene.agents]
    e = warp[:, -1]
    assert np.median(e[:, 1:]) < 2e-3
    assert e[:, roots].max() < 20e-3
    assert e[:, 1:].max() < 50e-3
    assert floor[:, -1].max() < 50e-3  # the floor itself is small over 10 steps


def test_bad_worlds_and_shapes_are_named(pair_env):
    w = WarpWorlds(pair_env.scene, 2, WARP_DEVICE)
    with pytest.raises(IndexError, match="outside 0..1"):
        w.set_state([2], np.zeros((1, w.nq)), np.zeros((1, w.nv)))
    with pytest.raises(ValueError, match=r"qvel: shape \(1, 3\)"):
        w.set_state([0], np.zeros((1, w.nq)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="mask of shape"):
        w.set_state(np.array([True, False, True]), np.zeros((2, w.nq)), np.zeros((2, w.nv)))
    with pytest.raises(ValueError, match="n_worlds"):
        WarpWorlds(pair_env.scene, 0)


def test_twenty_states_read_as_the_cpu_reader_reads_them(pair_env):
    """Every SimState field of 20 reference states (2 agents, the box in their hands), read by
    the batched torch reader from MuJoCo Warp, equals the CPU reader's from C MuJoCo within
    float32 tolerance: positions 1e-5 m, rotations 1e-5, velocities 1e-4 (m or rad)/s."""
    from sb3_synagent.envs.sim_state import StateReader
    from sb3_synagent.sim.warp_state import BatchedStateReader

    env = pair_env
    picks = starts(env, 20, seed=2)
    cpu, q, v = [], [], []
    reader = StateReader(env.scene)
    for clip, start in picks:
        env.reset(options={"clip": clip, "start": start})
        d = env.scene.data
        d.qpos[:], d.qvel[:] = d.qpos.astype(np.float32), d.qvel.astype(np.float32)
        env.scene.forward()
        cpu.append(reader.read())
        q.append(d.qpos.copy())
        v.append(d.qvel.copy())
    worlds = WarpWorlds(env.scene, len(picks), WARP_DEVICE)
    worlds.set_state(np.arange(len(picks)), np.stack(q), np.stack(v))
    batched = BatchedStateReader(worlds).read()
    tolerance = {"pos": 1e-5, "quat": 1e-5, "mat": 1e-5, "vel": 1e-4}
    for k, state in enumerate(cpu):
        got = batched.world(k)
        for name, value in got.items():
            kind = next(t for t in tolerance if t in name) if name != "joint_vel" else "vel"
            kind = "vel" if name.endswith(("linvel", "angvel")) else kind
            assert np.allclose(value, getattr(state, name), atol=tolerance[kind]), (k, name)
