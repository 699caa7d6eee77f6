"""Run folders: every value checked first, atomic numbering, Ctrl-C, resume rules, the logs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from sb3_synagent.algos import MAPPO
from sb3_synagent.cli.main import main
from sb3_synagent.training import run as run_module
from sb3_synagent.training.zoo import load_entry

from .test_train import _conf

ROOT = Path(__file__).resolve().parents[2]
DUO = "SynAgent/DuoImitation-v0"


@pytest.mark.parametrize("path", sorted((ROOT / "zoo_configs").glob("*.yml")), ids=lambda p: p.name)
def test_every_shipped_zoo_file_loads_with_its_values_checked(path):
    from stable_baselines3 import PPO

    from sb3_synagent.algos import DAggerPPO
    from sb3_synagent.pipeline.stage1 import Stage1Settings
    from sb3_synagent.pipeline.stage2 import Stage2Settings
    from sb3_synagent.pipeline.stage3 import TRAJ, Stage3Settings, variant_entries

    kind = path.name.split("_")[0]
    scenes = {
        "stage1": (("SynAgent/SoloImitation-v0", PPO), (DUO, MAPPO)),
        "stage2": (
            (DUO, DAggerPPO),
            ("SynAgent/PairImitation-v0", MAPPO),
            ("SynAgent/PairImitationCentral-v0", PPO),
        ),
        "stage3": ((TRAJ, DAggerPPO),),
    }
    assert kind in scenes, f"{path.name}: no check for this kind of file"
    for env_id, algo in scenes[kind]:
        entry = load_entry(path, env_id, algo)
        assert isinstance(entry.algo_kwargs["learning_rate"], float)
    settings = {"stage1": Stage1Settings, "stage2": Stage2Settings, "stage3": Stage3Settings}
    settings[kind].from_file(path)
    if kind == "stage3":  # every ablation's resolved entry is a valid entry of its algorithm
        from sb3_synagent.envs.registry import scene_config
        from sb3_synagent.pipeline.stage3 import _check_groups
        from sb3_synagent.training.zoo import check_entry, read_zoo_file

        raw = read_zoo_file(path)[TRAJ]
        for name, (algo_name, entry) in variant_entries(raw).items():
            cls = {"dagger": DAggerPPO, "mappo": MAPPO}[algo_name]
            checked = check_entry(entry, TRAJ, cls, f"{path.name}:{name}")
            _check_groups(scene_config(TRAJ, dataset="x", **checked.env_kwargs), path.name)


@pytest.mark.parametrize(
    "line, message",
    [
        ("  gamma: high", r"'SynAgent/DuoImitation-v0.gamma' = 'high'.*expected float"),
        ("  n_epochs: 2.5", r"\.n_epochs' = 2.5"),
        ("  normalize_advantage: sometimes", r"normalize_advantage' = 'sometimes'"),
        ("  target_kl: [0.1]", r"target_kl' = \[0.1\]"),
        ("  learning_rate: lin_fast", r"learning_rate' = 'lin_fast': not a schedule"),
    ],
)
def test_bad_hyperparameter_values_are_named_before_any_folder(
    agent_dataset, tmp_path, line, message
):
    conf = _conf(tmp_path, agent_dataset.root, line)
    text = conf.read_text()
    if line.split(":")[0].strip() in ("learning_rate",):
        text = text.replace("  learning_rate: lin_3e-4\n", "")
    conf.write_text(text)
    logs = tmp_path / "logs"
    with pytest.raises(ValueError, match=message):
        run_module.train("mappo", DUO, conf, log_folder=logs, progress=False)
    assert not logs.exists()


def test_numbers_written_1e_3_are_numbers(agent_dataset, tmp_path):
    conf = _conf(tmp_path, agent_dataset.root, "  gamma: 9.9e-1\n  n_timesteps: 1e3")
    conf.write_text(conf.read_text().replace("  n_timesteps: 64\n", ""))
    entry = load_entry(conf, DUO, MAPPO)
    assert entry.algo_kwargs["gamma"] == 0.99 and entry.n_timesteps == 1000
    assert entry.env_kwargs["action_mode"] == "residual"


def test_a_taken_run_number_goes_to_the_next(tmp_path, monkeypatch):
    """Two runs started together: the second's mkdir of the same number fails, so it takes
    the next one instead of failing with [Errno 17]."""
    real = Path.mkdir
    taken = []

    def racing(self, *args, **kwargs):
        if self.name == "SynAgent_DuoImitation-v0_1" and not taken:
            taken.append(self)
            real(self, *args, **kwargs)  # the other run got there first
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", racing)
    got = run_module.new_run_dir(tmp_path, "mappo", DUO)
    assert got.name == "SynAgent_DuoImitation-v0_2" and taken


def test_ctrl_c_saves_a_checkpoint_and_exits_130(agent_dataset, tmp_path, monkeypatch, capsys):
    from stable_baselines3.common.callbacks import BaseCallback

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= 40:
                raise KeyboardInterrupt
            return True

    conf = _conf(tmp_path, agent_dataset.root)
    with pytest.raises(run_module.TrainingInterrupted) as err:
        run_module.train(
            "mappo", DUO, conf, log_folder=tmp_path / "logs", progress=False, callbacks=[CtrlC()]
        )
    run, ckpt = err.value.run_dir, err.value.checkpoint
    # 2 slots x 16 steps a rollout: stopped at 40, saved as at its rollout's start
    assert json.loads((ckpt / "state.json").read_text())["num_timesteps"] == 32
    assert f"--resume {run}" in str(err.value)
    run_module.train("mappo", DUO, conf, resume_run=run, progress=False)
    assert (run / "final.zip").exists()

    def interrupted(*args, **kwargs):
        raise run_module.TrainingInterrupted(run, ckpt)

    monkeypatch.setattr(run_module, "train", interrupted)
    assert main(["train", "--algo", "mappo", "--env", DUO, "-conf", str(conf)]) == 130
    assert f"checkpoint saved in {ckpt}" in capsys.readouterr().err


def test_resume_keeps_the_runs_settings(agent_dataset, tmp_path):
    conf = _conf(tmp_path, agent_dataset.root)
    run = run_module.train("mappo", DUO, conf, log_folder=tmp_path / "logs", progress=False)
    with pytest.raises(ValueError, match="given with --resume"):
        run_module.train(
            "mappo",
            DUO,
            conf,
            resume_run=run,
            progress=False,
            env_overrides={"dataset": "elsewhere"},
        )
    (tmp_path / "x").mkdir()
    other = _conf(tmp_path / "x", agent_dataset.root, "  gamma: 0.9")
    with pytest.raises(ValueError, match=r"differs from the one .*\(gamma: None -> 0.9\)"):
        run_module.train("mappo", DUO, other, resume_run=run, progress=False)


@pytest.mark.parametrize("args", [["-n", "0"], ["--torch-threads", "0"], ["--save-freq", "-3"]])
def test_zero_and_negative_counts_are_argument_errors(tmp_path, args, capsys):
    with pytest.raises(SystemExit) as err:
        main(["train", "--algo", "mappo", "--env", DUO, "-conf", str(tmp_path / "x.yml"), *args])
    assert err.value.code == 2 and "positive integer" in capsys.readouterr().err


def test_the_logs_use_sb3s_names_and_carry_every_reward_term(agent_dataset, tmp_path):
    conf = _conf(tmp_path, agent_dataset.root)
    conf.write_text(conf.read_text().replace("n_timesteps: 64", "n_timesteps: 160"))
    run = run_module.train("mappo", DUO, conf, log_folder=tmp_path / "logs", progress=False)
    rows = list(csv.DictReader(open(run / "progress.csv")))
    keys = set(rows[-1])
    for name in (
        "policy_gradient_loss",
        "value_loss",
        "entropy_loss",
        "approx_kl",
        "clip_fraction",
        "loss",
        "explained_variance",
        "clip_range",
    ):
        assert f"train/{name}" in keys, name
    for name in (
        "reward_imitation",
        "reward_contact",
        "reward_energy",
        "dev_body_pos",
        "dev_ig",
        "dev_object_pos",
    ):
        assert f"rollout/{name}" in keys, name
    last = [r for r in rows if r.get("rollout/reward_imitation")][-1]
    assert 0.0 < float(last["rollout/reward_imitation"]) <= 1.0
    assert float(last["rollout/dev_body_pos"]) >= 0.0


def test_verbose_shows_the_traceback_and_corrupt_models_get_one_line(tmp_path, capsys):
    bad = tmp_path / "run"
    bad.mkdir()
    (bad / "config.json").write_text(
        json.dumps({"algo": "mappo", "env_id": DUO, "entry": {"normalize": False}})
    )
    (bad / "final.zip").write_bytes(b"PK\x03\x04 broken")
    assert main(["eval", "imitation", "--model", str(bad), "--dataset", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err
    assert (
        main(
            [
                "-v",
                "eval",
                "imitation",
                "--model",
                str(bad / "final.zip"),
                "--dataset",
                str(tmp_path),
            ]
        )
        == 2
    )
    assert "Traceback" in capsys.readouterr().err


def test_a_run_made_under_other_physics_is_refused(agent_dataset, tmp_path):
    """A run records the physics it was trained under; one from before the record (0.2.0:
    1/120 s x 4, implicitfast) or with another record is refused for evaluation and resume,
    naming the file, the field and what differs."""
    from sb3_synagent.training.runs import RunInfo

    conf = _conf(tmp_path, agent_dataset.root)
    run = run_module.train("mappo", DUO, conf, log_folder=tmp_path / "logs", progress=False)
    config = json.loads((run / "config.json").read_text())
    assert config["physics"]["timestep"] == pytest.approx(1 / 90)
    assert config["physics"]["substeps"] == 3 and config["physics"]["integrator"] == "implicitfast"
    assert RunInfo.read(run).env_id == DUO  # its own physics: accepted
    del config["physics"]
    (run / "config.json").write_text(json.dumps(config))
    message = (
        r"config.json: field .physics.: .*before 0.3.0\) \(armature: .*substeps: 4 here, 3 now"
    )
    with pytest.raises(ValueError, match=message):
        RunInfo.read(run)
    with pytest.raises(ValueError, match=r"substeps: 4 here, 3 now"):
        run_module.train("mappo", DUO, conf, resume_run=run, progress=False)
    # a run that asked for 4 substeps itself is run with them, and accepted
    config["env_kwargs"]["substeps"] = 4
    config["physics"] = {**config.get("physics", {}), **_physics(4)}
    (run / "config.json").write_text(json.dumps(config))
    assert RunInfo.read(run).env_kwargs["substeps"] == 4


def _physics(substeps):
    from sb3_synagent.sim.scene import physics_record

    return physics_record(30.0, substeps)


def test_nested_env_options_are_recorded_and_read_back(agent_dataset, tmp_path):
    """``env_kwargs.termination`` (a nested dataclass once checked) used to make the run
    folder's config.json unwritable; it is recorded as the mapping given and rebuilt."""
    from sb3_synagent.envs import make_scene
    from sb3_synagent.training.runs import RunInfo

    conf = _conf(tmp_path, agent_dataset.root)
    conf.write_text(
        conf.read_text().replace(
            "    action_mode: residual\n",
            "    action_mode: residual\n    termination: {object_error: 0.25, body_error: 0.3}\n",
        )
    )
    run = run_module.train("mappo", DUO, conf, log_folder=tmp_path / "logs", progress=False)
    stored = json.loads((Path(run) / "config.json").read_text())["env_kwargs"]["termination"]
    assert stored["object_error"] == 0.25 and stored["body_error"] == 0.3
    info = RunInfo.read(run)
    env = make_scene(info.env_id, **info.env_kwargs)
    assert env.config.termination.object_error == 0.25
    # resuming with the same options is allowed, with others refused
    run_module.train(
        "mappo",
        DUO,
        conf,
        resume_run=run,
        progress=False,
        env_overrides={"termination": {"object_error": 0.25, "body_error": 0.3}},
    )
