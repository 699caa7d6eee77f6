"""Stage III end to end on a few steps: a pair-scene teacher, the cVAE student with DAgger and
the reward switch, the ablations, the control table, a rerun and a refused rerun."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
import yaml

from sb3_synagent.common.folders import FolderSettingsError
from sb3_synagent.pipeline.adaptation import PAIR
from sb3_synagent.pipeline.coohoi import PAIR_GOAL, SOLO_GOAL, coohoi_entries
from sb3_synagent.pipeline.stage3 import LABELS, TRAJ, dagger_keys, run_stage3, variant_entries
from sb3_synagent.training.run import train

pytestmark = pytest.mark.slow  # trains every stage's runs end to end

NET = {"log_std_init": -1.6, "net_arch": {"pi": [32], "vf": [32]}}


@pytest.fixture(scope="module")
def pair_teacher(agent_dataset, tmp_path_factory):
    """A residual pair-scene run on the dataset's two-person clip."""
    tmp = tmp_path_factory.mktemp("pair_teacher")
    entry = {
        "n_timesteps": 128,
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 1,
        "n_envs": 1,
        "normalize": True,
        "policy": "CentralValuePolicy",
        "policy_kwargs": NET,
        "env_kwargs": {"action_mode": "residual", "max_episode_steps": 40},
    }
    conf = tmp / "teacher.yml"
    conf.write_text(yaml.safe_dump({PAIR: entry}))
    clips = [e.name for e in agent_dataset.clips if e.n_agents == 2]
    env = {"dataset": str(agent_dataset.root), "clips": clips}
    return train("mappo", PAIR, conf, env_overrides=env, run_dir=tmp / "pi_m", progress=False)


def _conf(tmp_path, **stage3):
    entry = {
        "n_timesteps": 256,  # 2 rounds of 2 scenes x 2 agents x 32 steps
        "n_steps": 32,
        "batch_size": 64,
        "n_epochs": 1,
        "n_envs": 2,
        "normalize": True,
        "policy": "CVAEPolicy",
        "policy_kwargs": {**NET, "latent_dim": 4, "encoder_arch": [16]},
        "env_kwargs": {
            "action_mode": "absolute",
            "absolute_scale": 0.25,
            "max_episode_steps": 40,
            "teacher_obs_terms": "imitation",
            "condition_terms": ["trajectory"],
        },
        "schedule": "prose",
        "kappa": 0,
        "eps": 2,
    }
    settings = {"switch_round": 1, "paths": {"line": "line:0.5,0"}, **stage3}
    path = tmp_path / "stage3_test.yml"
    path.write_text(yaml.safe_dump({"stage3": settings, TRAJ: entry}))
    return path


def test_variants_change_only_what_they_ablate():
    raw = {
        "policy": "CVAEPolicy",
        "policy_kwargs": {"latent_dim": 4, "net_arch": [8]},
        "env_kwargs": {"action_mode": "absolute"},
        "kappa": 3,
        "learning_rate": 1e-3,
    }
    v = variant_entries(raw)
    assert (
        v["student"][0] == "dagger" and v["student"][1]["env_kwargs"]["reward_task"] == "imitation"
    )
    algo, no_dagger = v["no_dagger"]
    assert algo == "mappo" and "kappa" not in no_dagger and no_dagger["learning_rate"] == 1e-3
    assert no_dagger["env_kwargs"]["reward_task"] == "trajectory"
    mlp = v["mlp_student"][1]
    assert mlp["policy"] == "CentralValuePolicy" and "latent_dim" not in mlp["policy_kwargs"]
    assert mlp["policy_kwargs"]["actor_keys"] == ["obs", "condition"]
    assert v["learned_prior"][1]["policy_kwargs"] == {**raw["policy_kwargs"], "prior": "learned"}


def test_the_coohoi_runs_take_the_students_budget_and_scene_not_its_groups():
    raw = {
        "n_envs": 4,
        "n_timesteps": 1000,
        "learning_rate": 1e-4,
        "kappa": 3,
        "policy": "CVAEPolicy",
        "policy_kwargs": {"latent_dim": 4, "critic_obs": "local", "net_arch": [8]},
        "env_kwargs": {
            "action_mode": "absolute",
            "teacher_obs_terms": "imitation",
            "condition_terms": ["trajectory"],
            "trajectory_horizon": 10,
        },
    }
    runs = coohoi_entries(raw, dagger_keys(), 1000, 0.3)
    (algo1, id1, solo), (algo2, id2, pair) = runs["coohoi_solo"], runs["coohoi"]
    assert (algo1, id1, algo2, id2) == ("ppo", SOLO_GOAL, "mappo", PAIR_GOAL)
    assert solo["n_timesteps"] + pair["n_timesteps"] == 1000 and solo["n_timesteps"] == 300
    assert solo["n_envs"] == 8 and pair["n_envs"] == 4
    assert solo["env_kwargs"] == {"action_mode": "absolute", "clip_agents": [0]}
    assert pair["env_kwargs"] == {"action_mode": "absolute"}
    assert solo["policy_kwargs"] == {"net_arch": [8]} and solo["policy"] == "MlpPolicy"
    assert pair["policy_kwargs"] == {"net_arch": [8], "critic_obs": "local"}
    assert "kappa" not in solo and solo["learning_rate"] == 1e-4
    assert list(coohoi_entries(raw, dagger_keys(), 1000, 0.0)) == ["coohoi"]


@pytest.fixture(scope="module")
def stage3(agent_dataset, pair_teacher, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("stage3")
    conf, out = _conf(tmp, threshold=0.25), tmp / "s3"  # not a standard threshold
    run_stage3([pair_teacher], agent_dataset.root, conf, out, progress=False)
    return conf, out


def test_stage3_trains_the_student_and_its_ablations_and_tables_control(
    agent_dataset, pair_teacher, stage3, tmp_path
):
    conf, out = stage3
    summary = json.loads((out / "stage3.json").read_text())
    assert set(summary["runs"]) == {
        "student",
        "no_switch",
        "no_dagger",
        "mlp_student",
        "learned_prior",
        "coohoi",
    }
    student = json.loads((out / "student" / "config.json").read_text())
    assert student["algo"] == "dagger" and student["entry"]["policy"] == "CVAEPolicy"
    progress = (out / "student" / "progress.csv").read_text().splitlines()
    head = progress[0].split(",")
    switched = [row.split(",")[head.index("reward_switch/trajectory")] for row in progress[1:]]
    assert switched[:2] == ["0.0", "1.0"]  # L = 1
    assert "reward_switch/trajectory" not in (out / "no_switch" / "progress.csv").read_text()
    assert json.loads((out / "no_dagger" / "config.json").read_text())["algo"] == "mappo"
    # the CooHOI-style baseline: a quarter of the budget alone, the rest in pairs from it
    solo = json.loads((out / "coohoi_solo" / "config.json").read_text())
    pair = json.loads((out / "coohoi" / "config.json").read_text())
    assert (solo["algo"], solo["env_id"], solo["n_timesteps"]) == ("ppo", SOLO_GOAL, 64)
    assert (pair["algo"], pair["env_id"], pair["n_timesteps"]) == ("mappo", PAIR_GOAL, 192)
    assert solo["env_kwargs"]["clip_agents"] == [0] and solo["n_envs"] == 4
    tables = json.loads((out / "control.json").read_text())["tables"]
    assert set(tables) == {LABELS[k] for k in summary["runs"]} | {
        LABELS["zero"],
        LABELS["untrained"],
    }
    episodes = json.loads((out / "control.json").read_text())["episodes"][LABELS["student"]]
    assert sorted({e["trajectory"] for e in episodes}) == ["clip", "line"]
    md = (out / "control.md").read_text()
    assert "training paths Dist." in md and LABELS["zero"] in md
    assert "success within 0.25 m" in md
    assert all("succ_2d@0.25" in r and "succ_2d@0.3" in r for r in tables[LABELS["student"]])
    assert (out / "control.png").stat().st_size > 1000
    # the same command again keeps everything; other settings are refused
    stamp = (out / "student" / "final.zip").stat().st_mtime_ns
    run_stage3([pair_teacher], agent_dataset.root, conf, out, progress=False)
    assert (out / "student" / "final.zip").stat().st_mtime_ns == stamp
    with pytest.raises(FolderSettingsError, match="switch_round"):
        run_stage3(
            [pair_teacher], agent_dataset.root, _conf(tmp_path, switch_round=2), out, progress=False
        )


def test_a_student_config_without_the_observation_groups_is_refused(
    agent_dataset, pair_teacher, tmp_path
):
    conf = _conf(tmp_path)
    data = yaml.safe_load(conf.read_text())
    del data[TRAJ]["env_kwargs"]["condition_terms"]
    conf.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match="condition_terms"):
        run_stage3([pair_teacher], agent_dataset.root, conf, tmp_path / "x", progress=False)


def test_play_carries_along_a_commanded_path_and_eval_control_tables_runs(
    agent_dataset, stage3, tmp_path, capsys
):
    from sb3_synagent.cli.main import main

    _, out = stage3
    video = tmp_path / "carry.mp4"
    args = ["play", "--dataset", str(agent_dataset.root), "--model", str(out / "student")]
    assert main(args + ["--path", "line:0.5,0", "--every", "4", "--out", str(video)]) == 0
    assert video.stat().st_size > 1000 and video.with_suffix(".png").stat().st_size > 1000
    own = tmp_path / "own.mp4"  # a route of one's own from the clip's start, not after it
    assert main(args + ["--path", "from:arc:0.5,45", "--every", "8", "--out", str(own)]) == 0
    assert "from:arc:0.5,45" in capsys.readouterr().out and own.stat().st_size > 1000
    assert main(["play", "--dataset", str(agent_dataset.root), "--path", "line:1,0"]) != 0
    assert "--path needs --model" in capsys.readouterr().err
    table = tmp_path / "control"
    models = [str(out / "student"), str(out / "no_dagger"), str(out / "coohoi")]
    args = ["eval", "control", "--model", *models]  # the baseline in its goal-task scene
    args += ["--dataset", str(agent_dataset.root), "--paths", "fwd=line:0.5,0", "--zero"]
    assert main(args + ["--out", str(table)]) == 0
    tables = json.loads(table.with_suffix(".json").read_text())["tables"]
    assert list(tables) == [*models, "zero action"]
    assert table.with_suffix(".png").stat().st_size > 1000
    assert all(rows[-1]["group"] == "all" for rows in tables.values())
    assert next(iter(tables.values()))[-1]["trials"] == 2  # one pair clip: own path + fwd
    assert main(args + ["--paths", "line:1,0"]) != 0
    assert "is not NAME=SPEC" in capsys.readouterr().err
    # any positive threshold; a prefix with a dot: every file is PREFIX + extension
    dotted = tmp_path / "wp_three.csv"
    assert main(args + ["--threshold", "0.25", "--out", str(dotted)]) == 0
    for ext in (".csv", ".json", ".md", ".png"):
        assert (tmp_path / f"wp_three.csv{ext}").exists(), ext
    assert not (tmp_path / "wp_three.json").exists()
    assert "success within 0.25 m" in (tmp_path / "wp_three.csv.md").read_text()
    # the steering issue's held-out set, tabled per kind of path
    held = tmp_path / "held"
    one = ["eval", "control", "--model", str(out / "student"), "--dataset", str(agent_dataset.root)]
    pace = ["--speed", "1.0", "--hold", "0.2", "--out", str(held)]
    assert main([*one, "--path-set", "heldout", *pace]) == 0
    kinds = (tmp_path / "held.kinds.md").read_text()
    assert all(f"| {k} |" in kinds for k in ("line1.0", "line1.5", "turn", "commanded"))
    starts = (tmp_path / "held.starts.md").read_text()  # a row per start: its 12 trials
    assert "| method | start |" in starts and "| 12 |" in starts
    run_episodes = json.loads((tmp_path / "held.json").read_text())["episodes"][
        str(out / "student")
    ]
    names = {e["trajectory"] for e in run_episodes}
    assert {"line1.0_-45", "line1.5_+45", "turn_left", "turn_right"} <= names


@pytest.mark.parametrize(
    "stage3, match",
    [
        ({"paths": {"wiggle": "zigzag:1,2"}}, r"'stage3.paths.wiggle'.*zigzag"),
        ({"paths": {"far": "line:nan,0"}}, r"'stage3.paths.far' = 'line:nan,0'.*must be finite"),
        ({"paths": {"far": "line:1e9,0"}}, r"'stage3.paths.far'.*at most 1000 m"),
        ({"paths": {"t": "turn:nan"}}, r"'stage3.paths.t'.*finite number of degrees"),
        ({"hold": float("inf")}, r"'stage3.hold' = inf: must be a number in \[0, 600\] s"),
        ({"speed": 50.0}, r"'stage3.speed' = 50.0: must be a number in \(0, 10\] m/s"),
        ({"threshold": float("inf")}, r"'stage3.threshold' = inf: must be a finite number"),
    ],
)
def test_a_bad_commanded_path_or_pace_is_named_before_any_training(
    agent_dataset, pair_teacher, tmp_path, stage3, match
):
    from sb3_synagent.common.schema import ConfigValueError

    conf = _conf(tmp_path, **stage3)
    with pytest.raises(ConfigValueError, match=r"stage3_test.yml: field " + match):
        run_stage3([pair_teacher], agent_dataset.root, conf, tmp_path / "x", progress=False)
    assert not (tmp_path / "x").exists()


def test_the_students_clips_are_the_entrys_when_given_and_must_have_a_teacher(
    agent_dataset, pair_teacher, tmp_path
):
    from types import SimpleNamespace

    from sb3_synagent.pipeline.stage3 import trained_clips

    runs = [SimpleNamespace(clips=["b", "a"]), SimpleNamespace(clips=["c"])]
    assert trained_clips(runs, None, "f.yml") == ["a", "b", "c"]
    assert trained_clips(runs, ["c", "a"], "f.yml") == ["a", "c"]
    with pytest.raises(ValueError, match=r"f\.yml: .*env_kwargs\.clips: 'd' has no teacher"):
        trained_clips(runs, ["a", "d"], "f.yml")
    # and from the command: a clip no teacher knows is refused before any training
    conf = _conf(tmp_path)
    data = yaml.safe_load(conf.read_text())
    data[TRAJ]["env_kwargs"]["clips"] = ["no_such_clip"]
    conf.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match="'no_such_clip' has no teacher"):
        run_stage3([pair_teacher], agent_dataset.root, conf, tmp_path / "x", progress=False)
    assert not (tmp_path / "x").exists()


def _weights(run: Path) -> dict:
    from sb3_synagent.training.runs import read_weights

    return read_weights(run / "final.zip")


def test_the_baseline_trained_beside_the_student_is_the_one_trained_after_it(
    agent_dataset, pair_teacher, stage3, tmp_path
):
    conf = _conf(tmp_path, ablations=[], baselines_beside=True)
    out = run_stage3([pair_teacher], agent_dataset.root, conf, tmp_path / "s3", progress=False)
    after, beside = _weights(stage3[1] / "coohoi"), _weights(out / "coohoi")
    assert after.keys() == beside.keys()
    assert all(torch.equal(after[k], beside[k]) for k in after)
    ours = _weights(out / "student")
    assert all(torch.equal(ours[k], v) for k, v in _weights(stage3[1] / "student").items())
