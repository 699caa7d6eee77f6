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
    run_control_episode,
    summarize_control,
    write_control,
)


def _ep(obj: str, d2: float, d3: float) -> ControlEpisode:
    return ControlEpisode("c", obj, "clip", 10, 10, d2, d3, "clip_end")


def test_rows_by_hand():
    eps = [_ep("box", 0.1, 0.15), _ep("box", 0.25, 0.35), _ep("box", 0.4, 0.4), _ep("box", 0.6, 1)]
    row = summarize_control(eps, "box")
    assert row["trials"] == 4
    assert row["dist_2d"] == pytest.approx(0.3375) and row["dist_3d"] == pytest.approx(0.475)
    assert (row["succ_2d@0.2"], row["succ_2d@0.3"], row["succ_2d@0.5"]) == (0.25, 0.5, 0.75)
    assert (row["succ_3d@0.2"], row["succ_3d@0.3"], row["succ_3d@0.5"]) == (0.25, 0.25, 0.75)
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
    line = run_control_episode(env, ReferencePD(), clip, "line:1.5,0", "line")
    clip_steps = env._refs[clip].n_steps
    assert env.ref.n_steps > clip_steps and line.planned == env.ref.n_steps - 1
    np.testing.assert_allclose(
        env.ref.object_pos[-1, :2], env._refs[clip].object_pos[-1, :2] + [1.5, 0], atol=1e-9
    )
    # PD tracking the clip never walks the extra 1.5 m: it ends at least ~1 m short
    assert line.final_dist_2d > 1.0
    eps = evaluate_control(env, ReferencePD(), [clip], {"line": "line:1.5,0"})
    assert [e.trajectory for e in eps] == ["clip", "line"]
    tables = {"PD": control_table(eps)}
    write_control(tables, {"PD": eps}, tmp_path / "control")
    md = (tmp_path / "control.md").read_text()
    assert "PD Dist." in md and "| all |" in md
    assert format_control(tables).splitlines()[0].startswith("| object |")
    assert (tmp_path / "control.csv").read_text().startswith("method,group,trials")
