"""Resumable checkpoints: the model, its optimiser and the normalisation statistics, as one unit.

A checkpoint is a folder ``<run>/checkpoints/step_<N>/`` holding ``model.zip`` (SB3's format:
weights, optimiser, hyperparameters), ``vecnormalize.npz`` (the ``VecNormalize`` running
statistics as arrays, never pickled) and ``state.json`` (steps and updates done, and the
algorithm's own counters: ``checkpoint_state()`` / ``restore_checkpoint_state()``), and
``manifest.json``, written last, naming each file with its size and SHA-256. The folder is built
under a temporary name and renamed into place, so a kill at any point leaves either the whole
new checkpoint or none of it. :func:`resume` takes the newest checkpoint whose manifest matches
its files, warns about any newer one that does not, and removes the temporary leftovers of a
killed write. The newest ``keep`` checkpoints are kept. The old ``progress.csv`` is kept as
``progress.<n>.csv`` so a resumed run loses no logged history.

Checkpoints are taken at rollout boundaries only (every rollout's start, before its first
step, once ``every`` steps have passed since the last), so a resumed run does the same rounds
as an uninterrupted one: the same round count, schedule and reward switch, and no steps past
its total. A run interrupted in the middle of a rollout (Ctrl-C) is saved as it was at that
rollout's start (:meth:`ResumableCheckpoint.rewind`): weights, optimiser, counters and
normalisation statistics; the part of the rollout it had collected is done again.
"""

from __future__ import annotations

import copy
import json
import shutil
import warnings
from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from sb3_synagent.common.io import (
    atomic_write_json,
    file_sha256,
    remove_stale_temporaries,
    temporary_dir,
)
from sb3_synagent.common.normstats import STATS, load_stats, save_stats

__all__ = ["MODEL", "STATS", "load_stats", "save_stats"]  # the stats' names, re-exported

CHECKPOINTS = "checkpoints"
MODEL, STATE, MANIFEST = "model.zip", "state.json", "manifest.json"
FORMAT = "sb3_synagent.checkpoint"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used (names the folder and what is wrong)."""


def find_vecnormalize(env) -> VecNormalize | None:
    while env is not None:
        if isinstance(env, VecNormalize):
            return env
        env = getattr(env, "venv", None)
    return None


def _step_of(folder: Path) -> int | None:
    tail = folder.name.removeprefix("step_")
    return int(tail) if folder.name.startswith("step_") and tail.isdigit() else None


def checkpoint_folders(run_dir: str | Path) -> list[Path]:
    """The run's checkpoint folders, newest (most steps) first, complete or not."""
    root = Path(run_dir) / CHECKPOINTS
    found = [p for p in root.glob("step_*") if p.is_dir() and _step_of(p) is not None]
    return sorted(found, key=lambda p: _step_of(p) or 0, reverse=True)


def verify(folder: Path) -> dict:
    """The checkpoint's ``state.json`` if its manifest matches its files, else a
    :class:`CheckpointError` saying what is wrong."""
    manifest = folder / MANIFEST
    if not manifest.exists():
        raise CheckpointError(f"{folder}: no {MANIFEST} (its write did not finish)")
    try:
        entries = json.loads(manifest.read_text())
    except json.JSONDecodeError as exc:
        raise CheckpointError(f"{manifest}: not JSON ({exc})") from None
    if entries.get("format") != FORMAT:
        raise CheckpointError(f"{manifest}: field 'format' is not '{FORMAT}'")
    for name, meta in entries.get("files", {}).items():
        path = folder / name
        if not path.exists():
            raise CheckpointError(f"{path}: missing (listed in {MANIFEST})")
        if path.stat().st_size != meta["bytes"] or file_sha256(path) != meta["sha256"]:
            raise CheckpointError(f"{path}: its bytes do not match {MANIFEST} (damaged)")
    if MODEL not in entries.get("files", {}):
        raise CheckpointError(f"{manifest}: lists no {MODEL}")
    return json.loads((folder / STATE).read_text())


def latest_checkpoint(run_dir: str | Path, warn: bool = True) -> Path | None:
    """The newest complete checkpoint folder of the run (None if there is none); every newer
    one that is incomplete or damaged is named in a warning."""
    for folder in checkpoint_folders(run_dir):
        try:
            verify(folder)
        except (CheckpointError, OSError, KeyError, json.JSONDecodeError) as exc:
            if warn:
                warnings.warn(
                    f"skipping checkpoint {folder}: {exc}; falling back to the "
                    "previous complete one",
                    stacklevel=2,
                )
            continue
        return folder
    return None


def save_checkpoint(
    model: BaseAlgorithm, run_dir: str | Path, keep: int = 2, _fail_after: str | None = None
) -> Path:
    """Write the checkpoint of ``model`` into ``run_dir/checkpoints/step_<N>/`` as one unit;
    keep the newest ``keep`` complete checkpoints. ``_fail_after`` (tests only) raises after
    the named part of the write, as a kill there would stop it."""
    root = Path(run_dir) / CHECKPOINTS
    remove_stale_temporaries(root)
    step = int(model.num_timesteps)
    tmp = temporary_dir(root, f"step_{step:012d}")

    def mark(part: str) -> None:
        if _fail_after == part:
            raise KeyboardInterrupt(f"injected failure after {part}")

    model.save(tmp / MODEL)
    mark(MODEL)
    files = [MODEL]
    norm = find_vecnormalize(model.get_env())
    if norm is not None:
        save_stats(norm, tmp / STATS)
        files.append(STATS)
        mark(STATS)
    atomic_write_json(
        tmp / STATE,
        {
            "num_timesteps": step,
            "n_updates": int(getattr(model, "_n_updates", 0)),
            "normalized": norm is not None,
            "algorithm": model.checkpoint_state() if hasattr(model, "checkpoint_state") else {},
        },
    )
    files.append(STATE)
    mark(STATE)
    atomic_write_json(
        tmp / MANIFEST,
        {
            "format": FORMAT,
            "files": {
                name: {"bytes": (tmp / name).stat().st_size, "sha256": file_sha256(tmp / name)}
                for name in files
            },
        },
    )
    mark(MANIFEST)
    final = root / f"step_{step:012d}"
    if final.exists():  # the same step saved again (training end right after a periodic one)
        try:
            verify(final)
            shutil.rmtree(tmp)  # the same weights are already saved whole
        except CheckpointError:
            shutil.rmtree(final)
    if tmp.exists():
        tmp.rename(final)
    mark("rename")
    complete = 0
    for folder in checkpoint_folders(run_dir):
        if (folder / MANIFEST).exists():
            complete += 1
            if complete > keep:
                shutil.rmtree(folder)
    return final


def resume(model: BaseAlgorithm, run_dir: str | Path) -> BaseAlgorithm:
    """Continue ``run_dir``'s run in ``model``, a new model built with the run's settings on
    its environment: weights and optimiser state from the newest complete checkpoint (tensors
    only, read with ``weights_only=True``: nothing is unpickled), the step count, and the
    normalisation statistics into the environment's ``VecNormalize``."""
    run_dir = Path(run_dir)
    remove_stale_temporaries(run_dir / CHECKPOINTS)
    folder = latest_checkpoint(run_dir)
    if folder is None:
        raise FileNotFoundError(
            f"{run_dir / CHECKPOINTS}: no complete checkpoint to resume "
            "from (the run saved none yet; start it without --resume)"
        )
    state = json.loads((folder / STATE).read_text())
    norm = find_vecnormalize(model.get_env())
    if state.get("normalized") and norm is None:
        raise ValueError(
            f"{run_dir}: the run was trained under VecNormalize; wrap the "
            "environment the same way to resume it"
        )
    if norm is not None and state.get("normalized"):
        load_stats(norm, folder / STATS)
    model.set_parameters(str(folder / MODEL), exact_match=True, device=model.device)
    model.num_timesteps = int(state["num_timesteps"])
    model._n_updates = int(state.get("n_updates", 0))
    if hasattr(model, "restore_checkpoint_state"):
        model.restore_checkpoint_state(state.get("algorithm", {}))
    progress = run_dir / "progress.csv"
    if progress.exists():
        n = sum(1 for _ in run_dir.glob("progress.*.csv"))
        progress.rename(run_dir / f"progress.{n}.csv")
    return model


class ResumableCheckpoint(BaseCallback):
    """Checkpoint at the first rollout boundary ``every`` environment steps after the last
    one, and when training ends; :meth:`rewind` puts the model back to the last boundary (an
    interrupted run is saved from there)."""

    def __init__(self, run_dir: str | Path, every: int, keep: int = 2, verbose: int = 0):
        super().__init__(verbose)
        if every < 1:
            raise ValueError(f"checkpoint interval must be at least 1 step, got {every}")
        self.run_dir = Path(run_dir)
        self.every = every
        self.keep = keep
        self._last = 0
        self._boundary: dict[str, Any] | None = None

    def _on_training_start(self) -> None:
        self._last = self.model.num_timesteps

    def _on_rollout_start(self) -> None:
        self._boundary = _snapshot(self.model)
        if self.model.num_timesteps - self._last >= self.every:
            self._last = self.model.num_timesteps
            save_checkpoint(self.model, self.run_dir, self.keep)

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        save_checkpoint(self.model, self.run_dir, self.keep)

    def rewind(self) -> bool:
        """Put the model back as it was at the start of the rollout in progress (weights,
        optimiser, step and update counts, the algorithm's counters, the normalisation
        statistics); False where no rollout started yet."""
        if self._boundary is None:
            return False
        _restore(self.model, self._boundary)
        return True


def _snapshot(model: BaseAlgorithm) -> dict[str, Any]:
    """What a rollout and its update change, copied (the rollout's start)."""
    norm = find_vecnormalize(model.get_env())
    return {
        "policy": copy.deepcopy(model.policy.state_dict()),
        "optimizer": copy.deepcopy(model.policy.optimizer.state_dict()),
        "num_timesteps": model.num_timesteps,
        "n_updates": getattr(model, "_n_updates", 0),
        "algorithm": copy.deepcopy(model.checkpoint_state())
        if hasattr(model, "checkpoint_state")
        else {},
        "norm": None
        if norm is None
        else (copy.deepcopy(norm.obs_rms), copy.deepcopy(norm.ret_rms), norm.returns.copy()),
    }


def _restore(model: BaseAlgorithm, snap: dict[str, Any]) -> None:
    model.policy.load_state_dict(snap["policy"])
    model.policy.optimizer.load_state_dict(snap["optimizer"])
    model.num_timesteps = snap["num_timesteps"]
    model._n_updates = snap["n_updates"]
    if hasattr(model, "restore_checkpoint_state"):
        model.restore_checkpoint_state(snap["algorithm"])
    norm = find_vecnormalize(model.get_env())
    if norm is not None and snap["norm"] is not None:
        norm.obs_rms, norm.ret_rms, norm.returns = copy.deepcopy(snap["norm"])
