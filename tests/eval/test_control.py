"""Trajectory-control evaluation: the final distances and success rates against hand-worked
values, and episodes along the clip's own and a commanded path."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
from sb3_synagent.eval.actors import ReferencePD
from sb3_synagent.eval.control import (
    ControlEpisode,
    control_table,
    evaluate_control,
    format_control,
    format_splits,
    run_control_episode,
    summarize_control,
    trained_clips,
    write_control,
)
from sb3_synagent.motion.paths import turned_path


def _ep(obj: str, d2: float, d3: float) -> ControlEpisode:
    return ControlEpisode("c", obj, "clip", 10, 10, d2, d3, "clip_end")


def test_rows_by_hand():
    eps = [_ep("box", 0.1, 0.15), _ep("box", 0.25, 0.35), _ep("box", 0.4, 0.4), _ep("box", 0.6, 1)]
    row = summarize_control(eps, "box")
    assert row["trials"] == 4
    assert row["dist_2d"] == pytest.approx(0.3375) and row["dist_3d"] == pytest.approx(0.475)
    assert (row["succ_2d@0.2"], row["succ_2d@0.3"], row["succ_2d@0.5"]) == (0.25, 0.5, 0.75)
    assert (row["succ_3d@0.2"], row["succ_3d@0.3"], row["succ_3d@0.5"]) == (0.25, 0.25, 0.75)
    assert (row["fell"], row["standing"]) == (0.0, 1.0)
    down = ControlEpisode("c", "box", "line", 4, 10, 0.9, 1.0, "root_height", True, False)
    row = summarize_control([*eps, down], "box")
    assert (row["fell"], row["standing"]) == (0.2, 0.8)
    table = control_table(eps + [_ep("chair", 0.0, 0.0)])
    assert [r["group"] for r in table] == ["box", "chair", "all"]
    assert table[-1]["trials"] == 5 and table[-1]["succ_2d@0.2"] == pytest.approx(0.4)


def test_episodes_along_the_clip_and_a_commanded_path(agent_dataset, tmp_path):
    config = EnvConfig(
        str(agent_dataset.root), n_agents=2, hands="none", duplicate=True, task="trajectory",
        action_mode="residual", random_start=False,
    )  # fmt: skip
    env = CoopManipulationEnv(config)
    clip = env.clip_names[0]
    own = run_control_episode(env, ReferencePD(), clip)
    final = env.reader.read().object_pos
    goal = env.ref.object_pos[-1]
    assert own.final_dist_3d == pytest.approx(float(np.linalg.norm(final - goal)))
    assert own.final_dist_2d == pytest.approx(float(np.linalg.norm(final[:2] - goal[:2])))
    assert own.planned == env.ref.n_steps - 1 and own.object == env.object_name
    roots = env.reader.read().body_pos[:, 0, 2]
    assert own.standing == bool((roots >= 0.6).all())
    assert own.fell == (own.termination == "root_height")
    line = run_control_episode(env, ReferencePD(), clip, "line:1.5,0", "line")
    clip_steps = env.library.refs[clip].n_steps
    assert env.ref.n_steps > clip_steps and line.planned == env.ref.n_steps - 1
    np.testing.assert_allclose(
        env.ref.object_pos[-1, :2], env.library.refs[clip].object_pos[-1, :2] + [1.5, 0], atol=1e-9
    )
    # PD tracking the clip never walks the extra 1.5 m: it ends at least ~1 m short
    assert line.final_dist_2d > 1.0
    # from rest at 0.5 m/s^2 to 0.5 m/s: 0.25 m in the first second, then 1.25 m in 2.5 s
    ramped = run_control_episode(env, ReferencePD(), clip, "line:1.5,0", "line", accel=0.5)
    hold = round(1.0 / env.ref.dt)
    tail = env.ref.object_pos[clip_steps - 1 :, 0] - env.ref.object_pos[clip_steps - 1, 0]
    half = round(0.5 / env.ref.dt)
    assert ramped.planned - line.planned == half  # 3.5 s against 3 s
    np.testing.assert_allclose(tail[: 2 * half + 1 : half], [0, 0.0625, 0.25], atol=1e-9)
    assert tail[-hold - 1] == pytest.approx(1.5)
    turned = run_control_episode(env, ReferencePD(), clip, "turn:90", "turn")
    own_path = env.library.refs[clip].object_pos
    assert turned.planned == own.planned  # the clip's timing, another route
    np.testing.assert_allclose(env.ref.object_pos, turned_path(own_path, 90.0))
    eps = evaluate_control(env, ReferencePD(), [clip], {"line": "line:1.5,0"})
    assert [e.trajectory for e in eps] == ["clip", "line"]
    tables = {"PD": control_table(eps)}
    write_control(tables, {"PD": eps}, tmp_path / "control")
    md = (tmp_path / "control.md").read_text()
    assert "PD Dist." in md and "| all |" in md
    assert format_control(tables).splitlines()[0].startswith("| object |")
    assert (tmp_path / "control.csv").read_text().startswith("method,group,trials")


def test_clips_not_trained_on_are_new_trajectories(agent_dataset, tmp_path):
    root = str(agent_dataset.root)
    names = [e.name for e in agent_dataset.clips]
    assert all(trained_clips({"dataset": root}, root)(n) for n in names)
    picked = trained_clips({"dataset": root, "clips": names[:1]}, root)
    assert [picked(n) for n in names] == [True] + [False] * (len(names) - 1)
    subset = agent_dataset.clips[-1].subset
    by_subset = trained_clips({"dataset": root, "subset": subset}, root)
    assert [by_subset(e.name) for e in agent_dataset.clips] == [
        e.subset == subset for e in agent_dataset.clips
    ]
    # the same clip names in another folder are other clips
    assert not trained_clips({"dataset": str(tmp_path)}, root)(names[0])
    assert trained_clips({}, root)(names[0])  # a shipped model: no dataset recorded
    config = EnvConfig(
        root, n_agents=2, hands="none", duplicate=True, task="trajectory",
        action_mode="residual", random_start=False, max_episode_steps=5,
    )  # fmt: skip
    env = CoopManipulationEnv(config)
    eps = evaluate_control(env, ReferencePD(), env.clip_names[:2], None, trained=picked)
    assert [e.trajectory for e in eps] == ["clip", "new clip"]
    md = format_splits({"PD": eps})
    assert md.splitlines()[-1].endswith("| 1 / 1 |")  # one training, one new
