"""rl-baselines3-zoo style hyperparameter files, read safely.

A YAML file maps environment ids (or ``default``) to hyperparameters: ``n_envs``,
``n_timesteps``, ``policy``, ``policy_kwargs``, ``env_kwargs``, ``normalize`` and the
algorithm's own arguments under their SB3 names. The zoo evaluates Python strings found in such
files (``policy_kwargs: "dict(net_arch=[64])"``); we never do: write mappings as YAML mappings.
Schedules are written ``lin_<value>`` (linear decay to 0), as in the zoo.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any

import yaml

RUN_KEYS = {"n_envs", "n_timesteps", "policy", "policy_kwargs", "env_kwargs", "normalize",
            "normalize_kwargs"}
REFUSED = {"env_wrapper", "callback", "frame_stack", "vec_env_wrapper"}


def algorithm_arguments(algo: type) -> set[str]:
    """Keyword arguments the algorithm's constructors accept (through its bases)."""
    names: set[str] = set()
    for cls in algo.__mro__:
        init = cls.__dict__.get("__init__")
        if init is None:
            continue
        for p in inspect.signature(init).parameters.values():
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
                names.add(p.name)
    return names - {"self", "policy", "env", "_init_setup_model", "seed", "device", "verbose",
                    "tensorboard_log"}


def _schedule(value: Any, where: str):
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            start = float(value[4:])
        except ValueError:
            raise ValueError(f"{where}: '{value}' is not a schedule (lin_<number>)") from None
        return lambda progress: progress * start
    return value


def load_hyperparams(path: str | Path, env_id: str, algo: type) -> dict[str, Any]:
    """The hyperparameters for ``env_id`` (its own entry, else ``default``), validated."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of environment ids to hyperparameters")
    key = env_id if env_id in data else "default" if "default" in data else None
    if key is None:
        raise KeyError(f"{path}: no entry '{env_id}' and no 'default' (entries: "
                       f"{', '.join(map(str, data))})")
    hp = dict(data[key] or {})
    raw = dict(hp)
    allowed = RUN_KEYS | algorithm_arguments(algo)
    for name, value in hp.items():
        where = f"{path}: field '{key}.{name}'"
        if name in REFUSED:
            raise ValueError(f"{where}: not supported (the zoo evaluates it as Python code; "
                             "we do not run code from configuration files)")
        if name not in allowed:
            raise ValueError(f"{where}: unknown hyperparameter for {algo.__name__}")
        if name in ("policy_kwargs", "env_kwargs", "normalize_kwargs") and isinstance(value,
                                                                                     str):
            raise ValueError(f"{where}: write it as a YAML mapping, not a Python string (we "
                             "never evaluate strings)")
    for name in ("learning_rate", "clip_range"):
        if name in hp:
            hp[name] = _schedule(hp[name], f"{path}: field '{key}.{name}'")
    hp["_entry"], hp["_raw"] = key, raw  # the entry's name and its values as written
    return hp
