"""Command-line numbers and paths refused when parsed, naming the option and its range."""

from __future__ import annotations

import re

import pytest

from sb3_synagent.cli.main import main


def _refused(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    return capsys.readouterr().err


PLAY = ["play", "--dataset", "no_such_folder", "--model", "pretrained:stage3-tiny"]


@pytest.mark.parametrize(
    "more, message",
    [
        (["--path", "line:inf,0"], r"argument --path: path 'line:inf,0': .* must be finite"),
        (["--path", "line:nan,0"], r"argument --path: .* must be finite"),
        (["--path", "line:1e9,0"], r"argument --path: path 'line:1e9,0': 1e\+09 m long; at most"),
        (["--path", "arc:1e6,90"], r"argument --path: .* m long; at most 1000 m"),
        (["--path", "turn:nan"], r"argument --path: path 'turn:nan': .* finite number"),
        (["--path", "from:line:inf,0"], r"argument --path: .* must be finite"),
        (["--speed", "nan"], r"argument --speed: 'nan': must be a number in \(0, 10\] m/s"),
        (["--speed", "inf"], r"argument --speed: 'inf': must be a number in \(0, 10\] m/s"),
        (["--speed", "0"], r"argument --speed: '0': must be a number in \(0, 10\]"),
        (["--hold", "inf"], r"argument --hold: 'inf': must be a number in \[0, 600\] s"),
        (["--accel", "nan"], r"argument --accel: 'nan': must be a number in \[0, 20\] m/s\^2"),
        (["--size", "abc"], r"argument --size: 'abc' is not WIDTHxHEIGHT in pixels"),
        (["--size", "10x99999"], r"argument --size: '10x99999' is not WIDTHxHEIGHT"),
    ],
)
def test_play_refuses_bad_numbers_when_parsed(more, message, capsys):
    err = _refused([*PLAY, *more], capsys)
    assert re.search(message, err), err


@pytest.mark.parametrize(
    "more, message",
    [
        (["--paths", "p=line:inf,0"], r"--paths p: path 'line:inf,0': .* must be finite"),
        (["--paths", "p=line:1e9,0"], r"--paths p: .* at most 1000 m"),
        (["--paths", "p=turn:nan"], r"--paths p: .* finite number of degrees"),
    ],
)
def test_eval_control_names_a_bad_path_before_any_work(more, message, capsys):
    code = main(["eval", "control", "--model", "no_such_run", *more])
    assert code == 2
    assert re.search(message, capsys.readouterr().err)


def test_eval_control_refuses_a_threshold_that_is_not_a_positive_number(capsys):
    err = _refused(["eval", "control", "--model", "m", "--threshold", "nan"], capsys)
    assert "argument --threshold: 'nan' is not a positive number" in err


def test_evaluating_a_shipped_model_never_writes_into_the_package(tmp_path):
    from pathlib import Path

    from sb3_synagent.cli.evaluate import default_out
    from sb3_synagent.training.pretrained import ROOT, resolve

    shipped = resolve("pretrained:stage3-tiny")
    out = default_out(shipped, "control")
    assert out == Path("eval") / "stage3-tiny" / "control" and not out.is_absolute()
    assert not out.resolve().is_relative_to(ROOT.resolve())
    assert default_out(tmp_path / "run", "imitation") == tmp_path / "run" / "eval" / "imitation"


def test_device_auto_is_the_cpu_here_and_cuda_without_a_gpu_is_a_clear_error(capsys):
    import torch

    from sb3_synagent.training.devices import resolve_device

    if torch.cuda.is_available():
        pytest.skip("a CUDA GPU is visible: the refusal is for machines without one")
    assert resolve_device("auto") == "cpu" and resolve_device("CPU") == "cpu"
    with pytest.raises(ValueError, match="torch sees no CUDA GPU on this machine"):
        resolve_device("cuda")
    with pytest.raises(ValueError, match="not one of auto, cpu, cuda or cuda:N"):
        resolve_device("gpu0")
    for command in (["train", "--algo", "mappo", "--env", "x", "-conf", "c"], ["stage1"]):
        err = _refused([*command, "--device", "cuda:1"], capsys)
        assert "argument --device: device 'cuda:1': torch sees no CUDA GPU" in err


def test_policies_and_teachers_follow_the_device_given(agent_dataset, tmp_path):
    """``train(..., device=...)`` builds the model there (no CPU hard-coded)."""
    import json

    import yaml

    from sb3_synagent.algos import MAPPO
    from sb3_synagent.training.run import train

    conf = tmp_path / "c.yml"
    entry = {"n_timesteps": 32, "n_steps": 16, "batch_size": 16, "n_epochs": 1, "n_envs": 1}
    entry |= {"policy": "CentralValuePolicy", "policy_kwargs": {"net_arch": [8]}}
    entry["env_kwargs"] = {"hands": "none", "max_episode_steps": 10}
    conf.write_text(yaml.safe_dump({"SynAgent/DuoImitation-v0": entry}))
    seen = []

    class Spy(MAPPO):
        def _setup_model(self):
            super()._setup_model()
            seen.append(str(self.device))

    import sb3_synagent.training.run as run_module

    original = run_module.ALGOS["mappo"]
    run_module.ALGOS["mappo"] = Spy
    try:
        env = {"dataset": str(agent_dataset.root)}
        run = train("mappo", "SynAgent/DuoImitation-v0", conf, env_overrides=env,
                    run_dir=tmp_path / "r", progress=False, device="cpu")  # fmt: skip
    finally:
        run_module.ALGOS["mappo"] = original
    assert seen == ["cpu"] and json.loads((run / "config.json").read_text())["algo"] == "mappo"
