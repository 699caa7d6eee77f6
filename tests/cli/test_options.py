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
