import json

import pytest

from sb3_synagent.training.teachers import teacher_runs


def test_a_stage1_folder_gives_its_teachers_from_wherever_it_is_read(tmp_path, monkeypatch):
    # made from /work with --out runs/t1: its summary records paths relative to /work
    made = tmp_path / "work"
    folder = made / "runs" / "t1"
    groups = {
        "all": {"clips": ["a", "b"], "kept": ["a"], "solo": "runs/t1/all/solo_filter"},
        "g2": {"clips": ["c"], "kept": ["c"], "solo": "runs/t1/g2/solo"},
    }
    for name, g in groups.items():
        g["duo"] = f"runs/t1/{name}/duo"
    folder.mkdir(parents=True)
    (folder / "stage1.json").write_text(json.dumps({"groups": groups}))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    got = teacher_runs([folder])
    assert [t.name for t in got] == ["t1/all", "t1/g2"]
    assert [t.run for t in got] == [folder / "all" / "duo", folder / "g2" / "duo"]
    assert [t.solo for t in got] == [folder / "all" / "solo_filter", folder / "g2" / "solo"]
    assert [t.clips for t in got] == [("a",), ("c",)]


def test_a_shipped_imitation_model_teaches_the_stages_dataset(agent_dataset):
    """``pretrained:stage1-tiny`` as a teacher: every clip of the stage's dataset, and a bank
    that labels a duo scene of them."""
    import numpy as np

    from sb3_synagent.envs import make_scene
    from sb3_synagent.envs.config import ActionConvention
    from sb3_synagent.training.teachers import teacher_bank
    from sb3_synagent.wrappers.selfplay import slot_observations, slot_space

    (run,) = teacher_runs(["pretrained:stage1-tiny"], agent_dataset.root)
    assert run.name == "stage1-tiny"
    solo = [e.name for e in agent_dataset.clips if e.n_agents == 1]
    assert run.clips == tuple(solo)  # a duo model teaches the one-person clips
    env = make_scene(
        "SynAgent/DuoImitation-v0",
        dataset=str(agent_dataset.root),
        clips=solo,
        hands="none",
        action_mode="residual",
        residual_scale=0.25,
    )
    obs, _ = env.reset(seed=0)
    agent = env.possible_agents[0]
    bank = teacher_bank(
        [run], slot_space(env), env.action_space(agent), 2, ActionConvention.of(env.config)
    )
    slots = slot_observations(env, obs)
    labels = bank.labels(slots["obs"], np.zeros(2, int), slots["state"])
    assert labels.shape == (2, env.action_space(agent).shape[0]) and np.isfinite(labels).all()
    env.close()


def test_a_shipped_model_without_a_dataset_or_of_another_task_is_refused(agent_dataset):
    with pytest.raises(ValueError, match="records no clips; it teaches the stage's dataset"):
        teacher_runs(["pretrained:stage1-tiny"])
    with pytest.raises(ValueError, match="trajectory-task run .* cannot teach"):
        teacher_runs(["pretrained:stage3-tiny"], agent_dataset.root)
