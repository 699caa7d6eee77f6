"""Models shipped with the package, used by name: ``--model pretrained:<name>``.

A shipped model is a small run folder inside the package (``sb3_synagent/pretrained/<name>/``):
``config.json`` (the run's settings as :class:`~sb3_synagent.training.runs.RunInfo` reads them,
the dataset left out: the user names the clips to act on), ``policy.npz`` (the policy's
weights as plain float arrays: nothing pickled), ``vecnormalize.npz`` (its observation
statistics) and ``card.json`` (what it was trained on, with which command and commit, and what
it scored). Later stages add their models here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sb3_synagent.common.io import atomic_save_npz, atomic_write_json

PREFIX = "pretrained:"
ROOT = Path(__file__).resolve().parents[1] / "pretrained"
WEIGHTS = "policy.npz"


def available() -> list[str]:
    """Names of the shipped models."""
    if not ROOT.is_dir():
        return []
    return sorted(p.name for p in ROOT.iterdir() if (p / "config.json").exists())


def resolve(spec: str | Path) -> Path:
    """``pretrained:<name>`` -> its folder; any other path is returned as it is."""
    text = str(spec)
    if not text.startswith(PREFIX):
        return Path(spec)
    name = text[len(PREFIX) :]
    if name not in available():
        raise KeyError(f"no shipped model '{name}' (shipped: {', '.join(available()) or 'none'})")
    return ROOT / name


def card(name: str) -> dict:
    """A shipped model's card (``card.json``)."""
    return json.loads((resolve(PREFIX + name) / "card.json").read_text())


def export(run_dir: str | Path, out: str | Path, card_fields: dict) -> Path:
    """Write run ``run_dir``'s final policy as a shipped model folder ``out`` (float32 weight
    arrays, its statistics, its config without the dataset, and ``card_fields`` as the card)."""
    from sb3_synagent.training.runs import RunInfo, read_weights

    info = RunInfo.read(run_dir)
    out = Path(out)
    weights = read_weights(info.model_path())
    atomic_save_npz(
        out / WEIGHTS,
        **{
            k: v.detach()
            .cpu()
            .numpy()
            .astype(np.float32 if v.is_floating_point() else v.detach().cpu().numpy().dtype)
            for k, v in weights.items()
        },
    )
    stats = info.normalizer_path()
    if stats is not None:
        with np.load(stats, allow_pickle=False) as z:
            atomic_save_npz(out / "vecnormalize.npz", **{k: z[k] for k in z.files})
    config = json.loads((info.root / "config.json").read_text())
    kwargs = {k: v for k, v in config["env_kwargs"].items() if k not in ("dataset", "clips")}
    atomic_write_json(
        out / "config.json",
        {
            "algo": config["algo"],
            "env_id": config["env_id"],
            "entry": config["entry"],
            "env_kwargs": kwargs,
            "physics": config["physics"],  # RunInfo.read refused a run without it
            "normalize": stats is not None,
            "seed": config.get("seed"),
        },
    )
    atomic_write_json(out / "card.json", card_fields)
    return out
