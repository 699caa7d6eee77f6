"""The one owner of ``vecnormalize.npz``: ``VecNormalize``'s running statistics as arrays.

Fields: ``ret_mean``, ``ret_var``, ``ret_count`` (the return statistics); per observation
key (``""`` for a Box observation), ``obs_mean__<key>``, ``obs_var__<key>``,
``obs_count__<key>``; and the transform's settings, ``setting__<name>`` for ``clip_obs``,
``clip_reward``, ``epsilon``, ``gamma``, ``norm_obs`` and ``norm_reward`` (a file written
before they were saved reads as ``VecNormalize``'s defaults, what every run then used).
Written atomically, read with ``allow_pickle=False``. Checkpoints, run folders, shipped
models, frozen teachers and the stage starts all go through these functions.
The ``VecNormalize`` is duck-typed (its ``obs_rms`` and ``ret_rms``): no SB3 import here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sb3_synagent.common.io import atomic_save_npz

STATS = "vecnormalize.npz"


def _obs_rms(norm: Any) -> dict[str, Any]:
    return norm.obs_rms if isinstance(norm.obs_rms, dict) else {"": norm.obs_rms}


#: ``VecNormalize``'s defaults: the settings of a file that saved none.
DEFAULT_SETTINGS: dict[str, float] = {
    "clip_obs": 10.0,
    "clip_reward": 10.0,
    "epsilon": 1e-8,
    "gamma": 0.99,
    "norm_obs": 1.0,
    "norm_reward": 1.0,
}


def save_stats(norm: Any, path: str | Path) -> None:
    """``norm``'s running statistics and settings as ``.npz`` arrays (atomically)."""
    out = {
        "ret_mean": norm.ret_rms.mean,
        "ret_var": norm.ret_rms.var,
        "ret_count": np.array(norm.ret_rms.count),
    }
    for name in DEFAULT_SETTINGS:
        out[f"setting__{name}"] = np.array(float(getattr(norm, name)))
    for key, r in _obs_rms(norm).items():
        out[f"obs_mean__{key}"], out[f"obs_var__{key}"] = r.mean, r.var
        out[f"obs_count__{key}"] = np.array(r.count)
    atomic_save_npz(path, **out)


def read_obs_stats(path: str | Path, key: str = "") -> tuple[np.ndarray, np.ndarray, float]:
    """``(mean, var, count)`` of observation ``key`` (``""``: a Box observation)."""
    with np.load(path, allow_pickle=False) as z:
        field = f"obs_mean__{key}"
        if field not in z:
            saved = sorted(k.removeprefix("obs_mean__") for k in z if k.startswith("obs_mean__"))
            raise KeyError(
                f"{path}: field '{field}' missing (statistics saved for observation keys {saved})"
            )
        return z[field].copy(), z[f"obs_var__{key}"].copy(), float(z[f"obs_count__{key}"])


def read_settings(path: str | Path) -> dict[str, float]:
    """The transform's settings saved with the statistics (``clip_obs``, ``epsilon``, ...)."""
    with np.load(path, allow_pickle=False) as z:
        return {
            name: float(z[f"setting__{name}"]) if f"setting__{name}" in z else default
            for name, default in DEFAULT_SETTINGS.items()
        }


def read_return_stats(path: str | Path) -> tuple[np.ndarray, np.ndarray, float]:
    """``(mean, var, count)`` of the returns."""
    with np.load(path, allow_pickle=False) as z:
        return z["ret_mean"].copy(), z["ret_var"].copy(), float(z["ret_count"])


def load_stats(norm: Any, path: str | Path) -> None:
    """Put the file's statistics into ``norm`` (every observation key it normalises)."""
    norm.ret_rms.mean, norm.ret_rms.var, norm.ret_rms.count = read_return_stats(path)
    for key, r in _obs_rms(norm).items():
        r.mean, r.var, r.count = read_obs_stats(path, key)
