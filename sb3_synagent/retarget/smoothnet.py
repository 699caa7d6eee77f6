"""SmoothNet (Zeng et al. 2022) for the hinge-angle sequences, trained by our own command.

The architecture: per channel, a temporal MLP over a window of 32 frames, Linear(32 -> 512),
three residual blocks (512 -> 256 -> 512, LeakyReLU, dropout 0.5), Linear(512 -> 32); loss L1
on the angles plus L1 on their accelerations. Its released weights are not reachable here, so
``synagent smoothnet train`` fits it on our clips with synthetic jitter (Gaussian noise and
occasional spikes) added to clean sequences. Each window is centred on its mean before the
network and the mean added back after (the net sees shapes, not absolute angles). At
inference, windows slide by one frame and overlapping outputs are averaged.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from sb3_synagent.common.io import atomic_write_bytes
from sb3_synagent.common.provenance import provenance

FORMAT = "sb3_synagent.smoothnet"
VERSION = 1


@dataclass
class SmoothNetConfig:
    window: int = 32
    hidden: int = 512
    res_hidden: int = 256
    blocks: int = 3
    dropout: float = 0.5


class _Block(nn.Module):
    def __init__(self, width: int, inner: int, dropout: float):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(width, inner),
            nn.LeakyReLU(0.2),
            nn.Dropout(dropout),
            nn.Linear(inner, width),
            nn.LeakyReLU(0.2),
            nn.Dropout(dropout),
        )

    def forward(self, x):
        return x + self.net(x)


class SmoothNet(nn.Module):
    """Maps windows ``(..., window)`` of one channel each to smoothed windows."""

    def __init__(self, config: SmoothNetConfig | None = None):
        super().__init__()
        self.config = c = config or SmoothNetConfig()
        self.encoder = nn.Sequential(nn.Linear(c.window, c.hidden), nn.LeakyReLU(0.2))
        self.blocks = nn.Sequential(
            *[_Block(c.hidden, c.res_hidden, c.dropout) for _ in range(c.blocks)]
        )
        self.decoder = nn.Linear(c.hidden, c.window)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        mean = x.mean(-1, keepdim=True)
        return self.decoder(self.blocks(self.encoder(x - mean))) + mean

    # -- inference -------------------------------------------------------------------------
    @torch.no_grad()
    def smooth(self, seq: np.ndarray) -> np.ndarray:
        """Smoothed ``(T, ...)`` angle sequence (unwrapped first)."""
        self.eval()
        w = self.config.window
        shape = seq.shape
        x = np.unwrap(np.asarray(seq, dtype=np.float64).reshape(shape[0], -1), axis=0)
        t = len(x)
        pad = max(w - t, 0)
        if pad:
            x = np.concatenate([x, np.repeat(x[-1:], pad, 0)])
        windows = np.lib.stride_tricks.sliding_window_view(x, w, axis=0)  # (S, C, W)
        out = self(torch.tensor(windows, dtype=torch.float32)).double().numpy()
        acc = np.zeros_like(x)
        count = np.zeros((len(x), 1))
        for s in range(out.shape[0]):
            acc[s : s + w] += out[s].T
            count[s : s + w] += 1
        return (acc / count)[:t].reshape(shape)

    # -- storage ---------------------------------------------------------------------------
    def save(self, path: str | Path, **meta) -> None:
        import io

        buf = io.BytesIO()
        torch.save(
            {
                "format": FORMAT,
                "version": VERSION,
                "config": asdict(self.config),
                "state_dict": self.state_dict(),
                "meta": meta,
            },
            buf,
        )
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> SmoothNet:
        path = Path(path)
        try:
            blob = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as exc:
            raise ValueError(
                f"{path}: not SmoothNet weights readable with weights_only=True "
                f"({type(exc).__name__}: {exc})"
            ) from exc
        if not isinstance(blob, dict) or blob.get("format") != FORMAT:
            raise ValueError(
                f"{path}: field 'format': expected '{FORMAT}' (make weights with "
                "'synagent smoothnet train')"
            )
        if blob.get("version") != VERSION:
            raise ValueError(f"{path}: field 'version': expected {VERSION}")
        net = cls(SmoothNetConfig(**blob["config"]))
        net.load_state_dict(blob["state_dict"])
        return net


def jitter(x: np.ndarray, rng: np.random.Generator, noise: float, spikes: float) -> np.ndarray:
    """``x`` plus Gaussian noise (``noise`` rad) and, on a ``spikes`` fraction of the values,
    a spike of up to five times that."""
    out = x + rng.normal(scale=noise, size=x.shape)
    hit = rng.random(x.shape) < spikes
    return out + hit * rng.uniform(-5 * noise, 5 * noise, x.shape)


def loss_fn(pred: torch.Tensor, clean: torch.Tensor) -> torch.Tensor:
    """L1 on the values plus L1 on the second differences (accelerations)."""
    acc = lambda v: v[..., 2:] - 2 * v[..., 1:-1] + v[..., :-2]  # noqa: E731
    return (pred - clean).abs().mean() + (acc(pred) - acc(clean)).abs().mean()


def train(
    sequences: list[np.ndarray],
    steps: int = 2000,
    batch: int = 256,
    noise: float = 0.03,
    spikes: float = 0.01,
    lr: float = 1e-3,
    seed: int = 0,
    config: SmoothNetConfig | None = None,
    progress: bool = True,
) -> tuple[SmoothNet, dict]:
    """Fit SmoothNet on clean angle sequences ``(T_i, C_i)`` (unwrapped); returns the net and
    its figures (train loss; on 10 % of the windows held out: the jittered input's and the
    output's mean absolute error and acceleration error)."""
    from tqdm import tqdm

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    net = SmoothNet(config)
    w = net.config.window
    windows = [
        np.lib.stride_tricks.sliding_window_view(np.unwrap(s, axis=0), w, axis=0).reshape(-1, w)
        for s in sequences
        if len(s) >= w
    ]
    if not windows:
        raise ValueError(f"no sequence has the {w} frames a window needs")
    data = np.concatenate(windows)
    rng.shuffle(data)
    n_val = max(len(data) // 10, 1)
    val, data = data[:n_val], data[n_val:]
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    bar = tqdm(range(steps), desc="smoothnet", unit="step", file=sys.stderr, disable=not progress)
    net.train()
    last = float("nan")
    for _ in bar:
        clean = data[rng.integers(0, len(data), batch)]
        noisy = jitter(clean, rng, noise, spikes)
        pred = net(torch.tensor(noisy, dtype=torch.float32))
        loss = loss_fn(pred, torch.tensor(clean, dtype=torch.float32))
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        last = float(loss.detach())
        bar.set_postfix(loss=f"{last:.4f}")
    net.eval()
    with torch.no_grad():
        noisy = jitter(val, np.random.default_rng(seed + 1), noise, spikes)
        pred = net(torch.tensor(noisy, dtype=torch.float32)).double().numpy()
    acc = lambda v: np.diff(v, 2, axis=-1)  # noqa: E731
    figures = {
        "train_loss": last,
        "windows": int(len(data)),
        "val_input_error": float(np.abs(noisy - val).mean()),
        "val_output_error": float(np.abs(pred - val).mean()),
        "val_input_accel_error": float(np.abs(acc(noisy) - acc(val)).mean()),
        "val_output_accel_error": float(np.abs(acc(pred) - acc(val)).mean()),
    }
    return net, figures


def save_trained(net: SmoothNet, path: str | Path, figures: dict, **settings) -> None:
    net.save(path, figures=figures, provenance=provenance(smoothnet=settings))
