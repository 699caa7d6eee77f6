"""Imports check what the numbers mean (units, floor, speed) and where each object comes from."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sb3_synagent.cli.main import main
from sb3_synagent.envs.terms import kernels
from sb3_synagent.motion.dataset import Dataset

from .helpers import intermimic_tensor

POS_COLUMNS = [slice(0, 3), slice(162, 318), slice(318, 321)]


@pytest.fixture
def clip_files(synth_dataset, tmp_path):
    """One real-format clip in metres and the same clip in millimetres."""
    solo = next(c for c in synth_dataset.iter_clips() if c.n_agents == 1)
    x = intermimic_tensor(solo)
    metres, mm = tmp_path / "m", tmp_path / "mm"
    metres.mkdir()
    mm.mkdir()
    torch.save(torch.as_tensor(x, dtype=torch.float32), metres / "s1_woodchair_000.pt")
    y = x.copy()
    for cols in POS_COLUMNS:
        y[:, cols] *= 1000.0
    torch.save(torch.as_tensor(y, dtype=torch.float32), mm / "s1_woodchair_000.pt")
    return metres, mm


def test_a_clip_in_millimetres_is_named_and_imports_with_its_unit(clip_files, tmp_path, capsys):
    metres, mm = clip_files
    out = tmp_path / "o"
    args = ["data", "import", "intermimic", "--catalogue-objects", "--out"]
    assert main([*args[:3], str(mm), *args[3:], str(out)]) == 2  # nothing imported: non-zero
    err = capsys.readouterr().err
    assert "looks like millimetres, pass --unit mm" in err and "nothing written" in err
    assert not out.exists()
    assert main([*args[:3], str(mm), *args[3:], str(out), "--unit", "mm"]) == 0
    a = Dataset.load(out).clip("s1_woodchair_000").agents[0]
    assert 1.0 < np.median(np.ptp(a.body_pos[..., 2], axis=1)) < 2.2


def test_objects_come_from_the_given_folder_unless_the_catalogue_is_asked_for(
    clip_files, tmp_path, capsys
):
    metres, _ = clip_files
    base = ["data", "import", "intermimic", str(metres), "--out"]
    assert main([*base, str(tmp_path / "a")]) == 2
    assert "no --objects folder" in capsys.readouterr().err
    assert main([*base, str(tmp_path / "b"), "--objects", str(tmp_path / "typo")]) == 2
    assert "typo: --objects folder not found" in capsys.readouterr().err
    empty = tmp_path / "objects"
    empty.mkdir()
    assert main([*base, str(tmp_path / "c"), "--objects", str(empty)]) == 2
    assert "unknown object 'woodchair'" in capsys.readouterr().err
    assert main([*base, str(tmp_path / "d"), "--objects", str(empty), "--catalogue-objects"]) == 0
    assert "object catalogue:woodchair: 1 clip(s)" in capsys.readouterr().out


def test_the_body_position_weights_never_divide_by_an_underflowed_sum():
    """Bodies a kilometre from the object (a clip in millimetres): exp(-5 d) underflows for
    every body, yet the weights are the same softmax and every deviation stays finite."""
    rng = np.random.default_rng(0)
    n, b = 1, 22
    pos, rpos = rng.normal(size=(n, b, 3)), rng.normal(size=(n, b, 3))
    quat = np.tile([1.0, 0, 0, 0], (n, b, 1))
    zeros = np.zeros((n, b, 3))
    for offset in (0.0, 1000.0):
        rig = rng.uniform(0.1, 1.0, (n, b, 3)) + offset
        out = kernels.body_deviations(
            pos, rpos, quat, quat, zeros, zeros, zeros, zeros, rig, rig, 5.0
        )
        d = np.linalg.norm(rig[0], axis=1)
        w = 0.5 / b + 0.5 * np.exp(-5 * (d - d.min())) / np.exp(-5 * (d - d.min())).sum()
        want = (w * ((pos - rpos) ** 2).sum(-1)[0]).sum()
        assert np.isfinite(out).all() and out[0, 0] == pytest.approx(want)
