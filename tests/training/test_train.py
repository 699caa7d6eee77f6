"""``synagent train``: zoo files read safely, run folders, resume after a stop."""

from __future__ import annotations

import csv
import json

import pytest

from sb3_synagent.algos import MAPPO
from sb3_synagent.callbacks.checkpoint import latest_checkpoint
from sb3_synagent.cli.main import main
from sb3_synagent.training.zoo import load_entry


def _conf(tmp_path, dataset, extra=""):
    path = tmp_path / "tiny.yml"
    path.write_text(f"""
SynAgent/DuoImitation-v0:
  n_envs: 1
  n_timesteps: 64
  policy: CentralValuePolicy
  policy_kwargs:
    critic_obs: global
    net_arch: {{pi: [32], vf: [32]}}
  env_kwargs:
    dataset: {dataset}
    hands: none
    action_mode: residual
  normalize: true
  n_steps: 16
  batch_size: 16
  n_epochs: 1
  learning_rate: lin_3e-4
{extra}""")
    return path


def _train(conf, *more: str) -> int:
    """``synagent train`` of MAPPO on the duplicated scene with file ``conf`` and ``more``."""
    return main(
        ["train", "--algo", "mappo", "--env", "SynAgent/DuoImitation-v0", "-conf", str(conf), *more]
    )


def test_train_writes_a_run_folder_and_resumes(agent_dataset, tmp_path, capsys):
    conf = _conf(tmp_path, agent_dataset.root)
    logs = tmp_path / "logs"
    assert _train(conf, "-f", str(logs), "--seed", "3", "--save-freq", "32") == 0
    run = logs / "mappo" / "SynAgent_DuoImitation-v0_1"
    assert str(run) in capsys.readouterr().out
    config = json.loads((run / "config.json").read_text())
    assert config["entry"]["learning_rate"] == "lin_3e-4" and config["seed"] == 3
    prov = json.loads((run / "provenance.json").read_text())
    assert prov["seed"] == 3 and prov["version"] and "command" in prov
    for name in ("final.zip", "vecnormalize.npz", "progress.csv"):
        assert (run / name).exists(), name
    last = latest_checkpoint(run)
    assert (last / "model.zip").exists() and (last / "vecnormalize.npz").exists()
    state = json.loads((last / "state.json").read_text())
    assert state["num_timesteps"] == 64
    assert config["env_kwargs"]["dataset"] == str(agent_dataset.root.resolve())
    # TensorBoard event files with the same scalars as progress.csv
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = sorted(run.glob("events.out.tfevents.*"))
    assert events, "no TensorBoard event file in the run folder"
    acc = EventAccumulator(str(events[0]))
    acc.Reload()
    steps = [e.step for e in acc.Scalars("time/fps")]
    rows = list(csv.DictReader(open(run / "progress.csv")))
    assert steps == [int(r["time/total_timesteps"]) for r in rows]
    # continue the same run to 128 steps: history kept, steps continue
    assert _train(conf, "-n", "128", "--resume", str(run), "--save-freq", "32") == 0
    state = json.loads((latest_checkpoint(run) / "state.json").read_text())
    assert state["num_timesteps"] == 128
    first = list(csv.DictReader(open(run / "progress.0.csv")))
    second = list(csv.DictReader(open(run / "progress.csv")))
    assert first and second
    assert int(second[-1]["time/total_timesteps"]) > int(first[-1]["time/total_timesteps"])


@pytest.mark.parametrize(
    "extra, message",
    [
        (
            "  gamma_typo: 0.9",
            "field 'SynAgent/DuoImitation-v0.gamma_typo' = 0.9: unknown hyperparameter",
        ),
        ("  callback: my.module.Callback", "not supported"),
        ("  n_steps: 0", r"field 'SynAgent/DuoImitation-v0.n_steps' = 0: expected int > 0"),
        ("  n_epochs: 0", r"n_epochs' = 0: expected int > 0"),
        ("  learning_rate: -1", r"learning_rate' = -1: expected float > 0"),
        ("  learning_rate: lin_-3e-4", r"learning_rate' = 'lin_-3e-4': expected float > 0"),
        ("  gamma: 2", r"gamma' = 2: expected float > 0 <= 1"),
        ("  gae_lambda: 1.5", r"gae_lambda' = 1.5: expected float >= 0 <= 1"),
        ("  clip_range: 0", r"clip_range' = 0: expected float > 0"),
        ("  ent_coef: -0.1", r"ent_coef' = -0.1: expected float >= 0"),
        ("  max_grad_norm: 0", r"max_grad_norm' = 0: expected float > 0"),
        (
            "  gamma: 0.9\n  normalize: {gamma: 0.99}",
            r"normalize.gamma' = 0.99: differs from the algorithm's gamma 0.9",
        ),
    ],
)
def test_bad_hyperparameters_are_named_with_their_file(agent_dataset, tmp_path, extra, message):
    extra = extra.replace("\\n", "\n")
    if "normalize:" in extra:  # in place of the file's own line
        conf = _conf(tmp_path, agent_dataset.root, extra.split("\n")[0])
        conf.write_text(conf.read_text().replace("  normalize: true", extra.split("\n")[1]))
    else:
        conf = _conf(tmp_path, agent_dataset.root, extra)
    with pytest.raises(ValueError, match=message) as err:
        load_entry(conf, "SynAgent/DuoImitation-v0", MAPPO)
    assert "tiny.yml" in str(err.value)


def test_the_normaliser_discounts_returns_with_the_algorithms_gamma(agent_dataset, tmp_path):
    from stable_baselines3.common.vec_env import VecNormalize

    from sb3_synagent.training.run import make_env

    conf = _conf(tmp_path, agent_dataset.root, "  gamma: 0.9")
    entry = load_entry(conf, "SynAgent/DuoImitation-v0", MAPPO)
    assert entry.gamma == 0.9
    kwargs = {**entry.env_kwargs, "dataset": str(agent_dataset.root)}
    vec = make_env("SynAgent/DuoImitation-v0", 1, kwargs, 0, entry.normalize, entry.gamma)
    assert isinstance(vec, VecNormalize) and vec.gamma == 0.9
    vec.close()
    default = load_entry(_conf(tmp_path, agent_dataset.root), "SynAgent/DuoImitation-v0", MAPPO)
    assert default.gamma == 0.99


def test_python_strings_are_never_evaluated(tmp_path):
    conf = tmp_path / "z.yml"
    conf.write_text('default:\n  policy_kwargs: "dict(net_arch=[64])"\n')
    with pytest.raises(ValueError, match="not a Python string"):
        load_entry(conf, "SynAgent/DuoImitation-v0", MAPPO)
    assert _train(conf, "-f", str(tmp_path)) == 2


def test_a_two_trial_sweep_lands_in_its_storage(agent_dataset, tmp_path, capsys):
    import optuna

    conf = _conf(tmp_path, agent_dataset.root)
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    assert (
        _train(
            conf,
            "-optimize",
            "--n-trials",
            "2",
            "-n",
            "64",
            "--sampler",
            "random",
            "--pruner",
            "median",
            "--storage",
            storage,
            "--study-name",
            "tiny",
            "--n-evaluations",
            "2",
            "-f",
            str(tmp_path),
        )
        == 0
    )
    assert "2 trial(s)" in capsys.readouterr().out
    study = optuna.load_study(study_name="tiny", storage=storage)
    assert len(study.trials) == 2
    assert all("learning_rate" in t.params for t in study.trials)
    # the first trial (never pruned: the median pruner waits for one) reported both
    # evaluations, and its value is the last one
    first = study.trials[0]
    assert first.state == optuna.trial.TrialState.COMPLETE
    assert sorted(first.intermediate_values) == [32, 64]
    assert first.value == first.intermediate_values[64]


def test_scene_processes_train_the_same_weights(agent_dataset, tmp_path, monkeypatch):
    """``--scene-processes 2`` (the policy acting in both processes) against 1: the same run."""
    import torch

    from sb3_synagent.training.runs import read_weights
    from sb3_synagent.wrappers import factory

    monkeypatch.setattr(factory, "_PROCESSES", 1)  # the flag sets it for the process
    conf = tmp_path / "two.yml"
    conf.write_text(
        _conf(tmp_path, agent_dataset.root).read_text().replace("n_envs: 1", "n_envs: 2")
    )
    weights = []
    for n in (1, 2):
        logs = tmp_path / f"logs{n}"
        assert _train(conf, "-f", str(logs), "--scene-processes", str(n)) == 0
        weights.append(read_weights(logs / "mappo" / "SynAgent_DuoImitation-v0_1" / "final.zip"))
    assert weights[0].keys() == weights[1].keys()
    for key, value in weights[0].items():
        assert torch.equal(value, weights[1][key]), key
