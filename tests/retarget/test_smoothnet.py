import numpy as np
import pytest
import torch

from sb3_synagent.cli.main import main
from sb3_synagent.retarget.smoothnet import SmoothNet, SmoothNetConfig, train


def _smooth_sequences(rng, n=12, t=120, c=6):
    time = np.arange(t)[:, None] / 30.0
    return [
        np.sin(2 * np.pi * rng.uniform(0.2, 1.0, c) * time + rng.uniform(0, 6, c))
        * rng.uniform(0.2, 1.0, c)
        for _ in range(n)
    ]


def test_architecture_is_smoothnets():
    net = SmoothNet()
    assert net.encoder[0].in_features == 32 and net.encoder[0].out_features == 512
    assert len(net.blocks) == 3
    assert net.blocks[0].net[0].out_features == 256 and net.blocks[0].net[2].p == 0.5
    assert net.decoder.out_features == 32


def test_training_learns_to_remove_jitter_and_weights_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    net, fig = train(
        _smooth_sequences(rng),
        steps=300,
        batch=128,
        seed=0,
        progress=False,
        config=SmoothNetConfig(hidden=128, res_hidden=64),
    )
    assert fig["val_output_error"] < 0.7 * fig["val_input_error"]
    assert fig["val_output_accel_error"] < 0.3 * fig["val_input_accel_error"]
    path = tmp_path / "w.pt"
    net.save(path)
    again = SmoothNet.load(path)
    seq = _smooth_sequences(np.random.default_rng(1), n=1, t=50)[0]
    noisy = seq + np.random.default_rng(2).normal(scale=0.03, size=seq.shape)
    np.testing.assert_allclose(again.smooth(noisy), net.smooth(noisy), atol=1e-6)
    assert np.abs(net.smooth(noisy) - seq).mean() < np.abs(noisy - seq).mean()
    assert net.smooth(noisy[:10]).shape == (10, seq.shape[1])  # shorter than a window


def test_foreign_files_are_refused(tmp_path):
    bad = tmp_path / "bad.pt"
    torch.save({"format": "other"}, bad)
    with pytest.raises(ValueError, match="field 'format'"):
        SmoothNet.load(bad)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"\x00\x01")
    with pytest.raises(ValueError, match="weights_only=True"):
        SmoothNet.load(junk)


def test_cli_trains_on_a_dataset(agent_dataset, tmp_path, capsys):
    out = tmp_path / "sn.pt"
    assert (
        main(
            [
                "smoothnet",
                "train",
                "--dataset",
                str(agent_dataset.root),
                "--out",
                str(out),
                "--steps",
                "30",
                "--batch",
                "32",
            ]
        )
        == 0
    )
    assert "held-out windows" in capsys.readouterr().out
    SmoothNet.load(out)
