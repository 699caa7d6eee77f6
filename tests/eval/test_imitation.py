"""The imitation metrics against hand-worked numbers, the table files, and the PD baseline."""

import json
import math

import numpy as np
import pytest

from sb3_synagent.envs import make_scene
from sb3_synagent.eval.actors import ReferencePD
from sb3_synagent.eval.imitation import (
    EpisodeResult,
    evaluate,
    imitation_table,
    summarize,
    write_tables,
)


def _ep(clip, subset, ok, length, reward, body, obj):
    return EpisodeResult(
        clip, subset, ok, length, reward, body, obj, "clip_end" if ok else "object_error"
    )


def test_summary_weights_errors_by_success_rate():
    eps = [
        _ep("a", "s", True, 100, 80.0, 0.02, 0.04),
        _ep("b", "s", True, 100, 60.0, 0.04, 0.08),
        _ep("c", "s", False, 20, 10.0, 0.30, 0.40),
        _ep("d", "s", False, 40, 30.0, 0.1, 0.1),
    ]
    row = summarize(eps)
    assert row["succ_rate"] == 0.5
    assert row["ep_len"] == 65.0 and row["reward"] == 45.0
    # mean error of the successful episodes (3 cm, 6 cm) divided by the success rate
    assert row["e_h_cm"] == pytest.approx(6.0) and row["e_o_cm"] == pytest.approx(12.0)


def test_nothing_succeeds_gives_inf_and_json_null(tmp_path):
    eps = [_ep("a", "s1", False, 10, 1.0, 0.3, 0.3), _ep("b", "s2", True, 50, 9.0, 0.01, 0.02)]
    rows = imitation_table(eps)
    assert [r["group"] for r in rows] == ["s1", "s2", "all"]
    assert math.isinf(rows[0]["e_h_cm"]) and rows[1]["e_h_cm"] == pytest.approx(1.0)
    assert rows[2]["e_h_cm"] == pytest.approx(2.0)  # 1 cm / success rate 0.5
    write_tables({"m": rows}, {"m": eps}, tmp_path / "t")
    data = json.loads((tmp_path / "t.json").read_text())
    assert data["tables"]["m"][0]["e_h_cm"] is None
    assert len(data["episodes"]["m"]) == 2
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert lines[0].startswith("method,group,episodes,succ_rate") and len(lines) == 4
    assert "| m | s1 |" in (tmp_path / "t.md").read_text()


@pytest.mark.parametrize("mode", ["absolute", "residual"])
def test_reference_pd_targets_are_the_next_reference_angles(agent_dataset, mode):
    env = make_scene(
        "SynAgent/SoloImitation-v0",
        dataset=str(agent_dataset.root),
        action_mode=mode,
        random_start=False,
    )
    env.reset(seed=0, options={"start": 5})
    act = ReferencePD()(env, {})["agent_0"]
    env.step({"agent_0": act})
    sc = env.scene
    target = sc.data.ctrl[sc.ctrl_index].reshape(env.ref.joint_angles[6].shape)
    inside = (env.ref.joint_angles[6] > sc.ctrl_low) & (env.ref.joint_angles[6] < sc.ctrl_high)
    np.testing.assert_allclose(target[inside], env.ref.joint_angles[6][inside], atol=1e-6)


def test_evaluate_runs_each_clip_from_frame_zero(agent_dataset):
    env = make_scene(
        "SynAgent/DuoImitation-v0",
        dataset=str(agent_dataset.root),
        random_start=False,
        max_episode_steps=None,
    )
    solo = [e.name for e in agent_dataset.clips if e.n_agents == 1]
    env.set_clips(solo)
    res = evaluate(env, ReferencePD())
    assert [r.clip for r in res] == solo
    for r in res:
        assert r.length >= 1 and r.body_error >= 0 and np.isfinite(r.reward)
        assert r.success == (r.termination == "clip_end")
