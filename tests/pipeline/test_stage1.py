"""Stage I end to end on a few steps: runs, weight hand-over, tables, curves, resume, filter."""

import json

import numpy as np
import pytest
import yaml

from sb3_synagent.envs import make_scene
from sb3_synagent.pipeline.stage1 import DUO, METHODS, SOLO, run_stage1
from sb3_synagent.pipeline.starts import noise_in_radians, start_at_reference_pd, start_from_solo
from sb3_synagent.training.run import ALGOS, make_env
from sb3_synagent.training.runs import actor_from_run

pytestmark = pytest.mark.slow  # trains every stage's runs end to end

NET = {"log_std_init": -1.6, "net_arch": {"pi": [32], "vf": [32]}}
ENTRY = {
    "n_timesteps": 512,
    "n_steps": 128,
    "batch_size": 128,
    "n_epochs": 1,
    "normalize": True,
    "env_kwargs": {"action_mode": "residual", "max_episode_steps": 40},
}


def _conf(tmp_path, **stage):
    conf = {
        "stage1": {"per_subset": False, "eval_freq": 256, **stage},
        SOLO: {**ENTRY, "n_envs": 2, "policy": "MlpPolicy", "policy_kwargs": NET},
        DUO: {
            **ENTRY,
            "n_envs": 1,
            "policy": "CentralValuePolicy",
            "policy_kwargs": {**NET, "critic_obs": "global"},
        },
    }
    path = tmp_path / "stage1_test.yml"
    path.write_text(yaml.safe_dump(conf))
    return path


@pytest.fixture(scope="module")
def stage1_run(agent_dataset, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("stage1")
    out = run_stage1(agent_dataset.root, _conf(tmp), tmp / "out", seed=0, progress=False)
    return agent_dataset, out


def test_stage1_writes_runs_tables_and_curves(stage1_run):
    ds, out = stage1_run
    solo_clips = sorted(e.name for e in ds.clips if e.n_agents == 1)
    summary = json.loads((out / "stage1.json").read_text())
    assert sorted(summary["groups"]["all"]["clips"]) == solo_clips
    assert "git_revision" in summary and summary["seed"] == 0
    for run in ("solo", "duo"):
        assert (out / "all" / run / "final.zip").exists()
        rows = (out / "all" / run / "evaluations.csv").read_text().splitlines()
        assert rows[0].startswith("timesteps,actor") and ",reference_pd," in rows[1]
        assert len(rows) >= 3  # the baseline, then at least two evaluations
    tables = json.loads((out / "imitation.json").read_text())["tables"]
    assert list(tables) == list(METHODS)
    for rows in tables.values():
        assert rows[-1]["group"] == "all" and rows[-1]["episodes"] == len(solo_clips)
    assert (out / "curves.png").stat().st_size > 10_000


def test_a_finished_stage_is_not_trained_again(stage1_run, agent_dataset):
    _, out = stage1_run
    before = {p: p.stat().st_mtime_ns for p in out.glob("all/*/final.zip")}
    conf = out.parent / "stage1_test.yml"
    run_stage1(agent_dataset.root, conf, out, seed=0, progress=False)
    assert {p: p.stat().st_mtime_ns for p in out.glob("all/*/final.zip")} == before


def test_duo_policy_starts_as_the_solo_policy(stage1_run):
    ds, out = stage1_run
    solo_dir = out / "all" / "solo"
    kwargs = json.loads((out / "all" / "duo" / "config.json").read_text())["env_kwargs"]
    vec = make_env(DUO, 1, kwargs, seed=0, normalize=True)
    model = ALGOS["mappo"](
        "CentralValuePolicy",
        vec,
        seed=0,
        device="cpu",
        n_steps=8,
        batch_size=8,
        policy_kwargs={**NET, "critic_obs": "global"},
    )
    start_from_solo(solo_dir)(model)
    scene = make_scene(DUO, **{**kwargs, "random_start": False})
    obs, _ = scene.reset(seed=0)
    solo_act = actor_from_run(solo_dir, scene)(scene, obs)
    own = np.stack([obs[a] for a in scene.possible_agents])
    full = vec.normalize_obs(
        {
            "obs": np.concatenate([own, np.eye(2, dtype=np.float32)], 1),
            "state": np.stack([scene.state()] * 2),
        }
    )
    duo_act, _ = model.policy.predict(full, deterministic=True)
    np.testing.assert_allclose(
        duo_act, np.stack([solo_act[a] for a in scene.possible_agents]), atol=1e-5
    )


def test_train_to_filter_reports_its_rounds(agent_dataset, tmp_path):
    conf = _conf(tmp_path, filter_rounds=2, filter_round_steps=256, filter_tolerance=0.0)
    out = run_stage1(agent_dataset.root, conf, tmp_path / "out", seed=1, progress=False)
    report = json.loads((out / "all" / "filter.json").read_text())
    first = report["rounds"][0]
    mean = np.mean(list(first["lengths"].values()))
    assert first["mean_length"] == pytest.approx(mean)
    for clip, length in first["lengths"].items():
        assert (clip in first["dropped"]) == (length < mean)
        if clip in first["dropped"]:
            assert "< mean" in first["dropped"][clip]
    assert set(report["kept"]) <= set(first["lengths"])
    kwargs = json.loads((out / "all" / "duo" / "config.json").read_text())["env_kwargs"]
    assert kwargs["clips"] == report["kept"]
    md = (out / "all" / "filter.md").read_text()
    assert "## Round 1" in md and f"Kept ({len(report['kept'])})" in md


def test_eval_imitation_command_writes_tables_and_a_video(stage1_run, tmp_path, capsys):
    from sb3_synagent.cli.main import main

    ds, out = stage1_run
    clip = next(e.name for e in ds.clips if e.n_agents == 1)
    prefix = tmp_path / "ev" / "imitation"
    assert (
        main(
            [
                "eval",
                "imitation",
                "--model",
                str(out / "all" / "duo" / "final.zip"),
                "--intermimic",
                str(out / "all" / "solo"),
                "--video",
                clip,
                "--out",
                str(prefix),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "| policy | all |" in printed and "| InterMimic-style | all |" in printed
    assert "| reference PD | all |" in printed
    rows = (prefix.parent / "imitation.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * 2  # header, then (subset, all) for each of three methods
    assert (prefix.parent / f"imitation_{clip}.mp4").stat().st_size > 1000


def test_eval_imitation_names_a_bad_run_folder(tmp_path, capsys):
    from sb3_synagent.cli.main import main

    assert main(["eval", "imitation", "--model", str(tmp_path)]) != 0
    assert "config.json" in capsys.readouterr().err


def test_warm_start_clones_reference_pd_into_an_absolute_solo_policy(agent_dataset, tmp_path):

    kwargs = {"dataset": str(agent_dataset.root), "hands": "none", "action_mode": "absolute"}
    vec = make_env(SOLO, 2, kwargs, seed=0, normalize=True)
    model = ALGOS["ppo"](
        "MlpPolicy", vec, seed=0, device="cpu", n_steps=8, batch_size=8, policy_kwargs=NET
    )

    def gap() -> float:  # policy vs reference action on fresh reset states, normalised obs
        obs = vec.venv.reset()
        ref = np.stack(vec.venv.env_method("reference_action"))
        act, _ = model.predict(vec.normalize_obs(obs), deterministic=True)
        return float(np.mean((act - ref) ** 2))

    before = gap()
    start_at_reference_pd(300, 30, tmp_path, seed=0, noise=(0.0, 0.05))(model)
    assert vec.obs_rms.count > 300  # statistics started from the samples
    record = json.loads((tmp_path / "warm_start.json").read_text())
    assert record["samples"] == 300 and record["loss_last_epoch"] < record["loss_first_epoch"]
    assert record["noise_radians"] == [0.0, 0.05]
    assert gap() < 0.5 * before
    with pytest.raises(ValueError, match="at least one noise level"):
        start_at_reference_pd(300, 30, tmp_path, noise=())


@pytest.mark.parametrize("mode", ["absolute", "residual"])
def test_noise_in_radians_sets_each_joints_log_std(agent_dataset, mode):

    kwargs = {
        "dataset": str(agent_dataset.root),
        "hands": "none",
        "action_mode": mode,
        "residual_scale": 0.25,
    }
    vec = make_env(SOLO, 1, kwargs, seed=0, normalize=True)
    model = ALGOS["ppo"](
        "MlpPolicy", vec, seed=0, device="cpu", n_steps=8, batch_size=8, policy_kwargs=NET
    )
    noise_in_radians(0.02)(model)
    std = model.policy.log_std.detach().exp().numpy()
    scene = make_scene(SOLO, **kwargs)
    scene.reset(seed=0)
    per_unit = 0.5 * (scene.scene.ctrl_high - scene.scene.ctrl_low)[0]
    if mode == "residual":
        per_unit = np.full_like(per_unit, 0.25)
    np.testing.assert_allclose(std * per_unit, 0.02, rtol=1e-5)


@pytest.mark.parametrize(
    "stage, message",
    [
        ({"noise_radians": 0}, r"field 'stage1.noise_radians' = 0: .*expected float > 0 or null"),
        ({"warm_start_samples": -5}, r"field 'stage1.warm_start_samples' = -5: .*int >= 0"),
        ({"eval_freq": 0.5}, r"field 'stage1.eval_freq' = 0.5: .*expected int > 0"),
        ({"warm_start_noise": 0.02}, r"field 'stage1.warm_start_noise' = 0.02: .*a list of float"),
        ({"warm_start_noise": []}, r"field 'stage1.warm_start_noise' needs at least one level"),
        ({"critic_warmup_steps": "10k"}, r"field 'stage1.critic_warmup_steps' = '10k'"),
        ({"per_subset": "sometimes"}, r"field 'stage1.per_subset' = 'sometimes'"),
        ({"warm_up": 3}, r"field 'stage1.warm_up' is unknown"),
    ],
)
def test_bad_stage1_settings_name_the_file_and_field(tmp_path, stage, message):
    from sb3_synagent.pipeline.stage1 import Stage1Settings

    path = _conf(tmp_path, **stage)
    with pytest.raises(ValueError, match=message) as err:
        Stage1Settings.from_file(path)
    assert str(path) in str(err.value)


def test_a_rerun_with_other_settings_is_refused_and_overwrite_keeps_the_users_files(
    agent_dataset, tmp_path
):
    from sb3_synagent.common.folders import FolderSettingsError

    conf, out = _conf(tmp_path), tmp_path / "out"
    run_stage1(agent_dataset.root, conf, out, seed=0, progress=False, steps=(128, 128))
    (out / "my_notes.txt").write_text("mine")
    before = (out / "imitation.json").read_text()
    with pytest.raises(FolderSettingsError, match=r"steps: \[128, 128\] -> \[256, 128\]") as err:
        run_stage1(agent_dataset.root, conf, out, seed=0, progress=False, steps=(256, 128))
    assert "--overwrite" in str(err.value)
    with pytest.raises(FolderSettingsError, match="env_overrides.residual_scale"):
        run_stage1(agent_dataset.root, conf, out, 0, {"residual_scale": 0.1}, False, (128, 128))
    assert (out / "imitation.json").read_text() == before  # nothing answered from old results
    run_stage1(
        agent_dataset.root, conf, out, seed=0, progress=False, steps=(256, 128), overwrite=True
    )
    assert (out / "my_notes.txt").read_text() == "mine"
    assert json.loads((out / "stage1.json").read_text())["steps"] == [256, 128]


def test_stage1_refuses_a_folder_it_did_not_make_and_checks_values_first(agent_dataset, tmp_path):
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "thesis.tex").write_text("x")
    with pytest.raises(FileExistsError, match="not made by this command"):
        run_stage1(agent_dataset.root, _conf(tmp_path), tmp_path / "busy", progress=False)
    bad = _conf(tmp_path)
    bad.write_text(bad.read_text().replace("action_mode: residual", "action_mode: Residual"))
    with pytest.raises(ValueError, match=r"action_mode' = 'Residual'.*'absolute', 'residual'"):
        run_stage1(agent_dataset.root, bad, tmp_path / "new", progress=False)
    assert not (tmp_path / "new").exists()  # checked before any folder is made


def test_eval_refuses_a_bad_zip_and_missing_statistics(stage1_run, tmp_path, capsys):
    import shutil

    from sb3_synagent.cli.main import main

    _, out = stage1_run
    run = tmp_path / "duo"
    shutil.copytree(out / "all" / "duo", run)
    ckpt = sorted((run / "checkpoints").glob("step_*"))[-1] / "model.zip"
    ckpt.write_bytes(b"not a zip")
    assert main(["eval", "imitation", "--model", str(ckpt), "--no-pd"]) == 2
    assert f"{ckpt}: not a readable model zip" in capsys.readouterr().err
    (run / "vecnormalize.npz").unlink()  # a normalize: true run without its statistics
    assert main(["eval", "imitation", "--model", str(run), "--no-pd"]) == 2
    assert f"{run / 'vecnormalize.npz'}: missing" in capsys.readouterr().err


def test_a_stage_killed_mid_run_continues_from_its_checkpoint(agent_dataset, tmp_path):
    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_synagent.pipeline.runs import train_or_resume
    from sb3_synagent.training.run import TrainingInterrupted

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= 200:
                raise KeyboardInterrupt
            return True

    conf, solo = _conf(tmp_path), tmp_path / "all" / "solo"
    env = {"dataset": str(agent_dataset.root)}
    args = dict(
        algo="ppo", env_id=SOLO, conf=conf, seed=0, env_overrides=env, progress=False, save_freq=64
    )
    with pytest.raises(TrainingInterrupted):
        train_or_resume(solo, callbacks=[CtrlC()], **args)
    assert not (solo / "final.zip").exists()
    train_or_resume(solo, **args)  # the same call again, as rerunning `stage1` makes it
    assert (solo / "final.zip").exists()
    assert (solo / "progress.0.csv").exists()  # resumed, its first part kept: not restarted
