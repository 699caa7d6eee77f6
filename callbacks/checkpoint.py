"""Resumable checkpoints: the model, its optimiser and the normalisation statistics, atomically.

``ResumableCheckpoint`` writes ``<run>/checkpoints/last.zip`` (SB3's format: weights, optimiser,
hyperparameters) every ``every`` environment steps and at the end of training, the
``VecNormalize`` running statistics as ``vecnormalize.npz`` (arrays, never pickled) and
``state.json`` (steps done). Each file is written to a temporary name and renamed, so a kill
leaves the previous checkpoint whole. :func:`resume` loads all of it back; the old
``progress.csv`` is kept as ``progress.<n>.csv`` so a resumed run loses no logged history.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from sb3_synagent.common.io import atomic_save_npz, atomic_write_json

CHECKPOINT = "checkpoints/last.zip"


def find_vecnormalize(env) -> VecNormalize | None:
    while env is not None:
        if isinstance(env, VecNormalize):
            return env
        env = getattr(env, "venv", None)
    return None


def _stats_arrays(norm: VecNormalize) -> dict[str, np.ndarray]:
    out = {"ret_mean": norm.ret_rms.mean, "ret_var": norm.ret_rms.var,
           "ret_count": np.array(norm.ret_rms.count)}
    rms = norm.obs_rms if isinstance(norm.obs_rms, dict) else {"": norm.obs_rms}
    for key, r in rms.items():
        out[f"obs_mean__{key}"], out[f"obs_var__{key}"] = r.mean, r.var
        out[f"obs_count__{key}"] = np.array(r.count)
    return out


def load_stats(norm: VecNormalize, path: Path) -> None:
    with np.load(path, allow_pickle=False) as z:
        norm.ret_rms.mean, norm.ret_rms.var = z["ret_mean"], z["ret_var"]
        norm.ret_rms.count = float(z["ret_count"])
        rms = norm.obs_rms if isinstance(norm.obs_rms, dict) else {"": norm.obs_rms}
        for key, r in rms.items():
            if f"obs_mean__{key}" not in z:
                raise KeyError(f"{path}: field 'obs_mean__{key}' missing: the statistics were "
                               "saved for other observation keys")
            r.mean, r.var = z[f"obs_mean__{key}"], z[f"obs_var__{key}"]
            r.count = float(z[f"obs_count__{key}"])


def save_checkpoint(model: BaseAlgorithm, run_dir: str | Path) -> Path:
    """Write the checkpoint of ``model`` into ``run_dir`` (atomically, file by file)."""
    run_dir = Path(run_dir)
    path = run_dir / CHECKPOINT
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.zip")
    model.save(tmp)
    os.replace(tmp, path)
    norm = find_vecnormalize(model.get_env())
    if norm is not None:
        atomic_save_npz(run_dir / "checkpoints" / "vecnormalize.npz", **_stats_arrays(norm))
    atomic_write_json(run_dir / "checkpoints" / "state.json",
                      {"num_timesteps": int(model.num_timesteps),
                       "n_updates": int(getattr(model, "_n_updates", 0)),
                       "normalized": norm is not None})
    return path


def resume(model: BaseAlgorithm, run_dir: str | Path) -> BaseAlgorithm:
    """Continue ``run_dir``'s run in ``model``, a new model built with the run's settings on
    its environment: weights and optimiser state from the last checkpoint (tensors only, read
    with ``weights_only=True``: nothing is unpickled), the step count, and the normalisation
    statistics into the environment's ``VecNormalize``."""
    run_dir = Path(run_dir)
    path = run_dir / CHECKPOINT
    if not path.exists():
        raise FileNotFoundError(f"{path}: no checkpoint to resume from (the run saved none "
                                "yet; start it without --resume)")
    state = json.loads((run_dir / "checkpoints" / "state.json").read_text())
    norm = find_vecnormalize(model.get_env())
    if state.get("normalized") and norm is None:
        raise ValueError(f"{run_dir}: the run was trained under VecNormalize; wrap the "
                         "environment the same way to resume it")
    if norm is not None and state.get("normalized"):
        load_stats(norm, run_dir / "checkpoints" / "vecnormalize.npz")
    model.set_parameters(str(path), exact_match=True, device=model.device)
    model.num_timesteps = int(state["num_timesteps"])
    model._n_updates = int(state.get("n_updates", 0))
    progress = run_dir / "progress.csv"
    if progress.exists():
        n = sum(1 for _ in run_dir.glob("progress.*.csv"))
        progress.rename(run_dir / f"progress.{n}.csv")
    return model


class ResumableCheckpoint(BaseCallback):
    """Checkpoint every ``every`` environment steps and when training ends."""

    def __init__(self, run_dir: str | Path, every: int, verbose: int = 0):
        super().__init__(verbose)
        if every < 1:
            raise ValueError(f"checkpoint interval must be at least 1 step, got {every}")
        self.run_dir = Path(run_dir)
        self.every = every
        self._last = 0

    def _on_training_start(self) -> None:
        self._last = self.model.num_timesteps

    def _on_step(self) -> bool:
        if self.model.num_timesteps - self._last >= self.every:
            self._last = self.model.num_timesteps
            save_checkpoint(self.model, self.run_dir)
        return True

    def _on_training_end(self) -> None:
        save_checkpoint(self.model, self.run_dir)
