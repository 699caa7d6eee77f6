"""rl-baselines3-zoo style hyperparameter files, read safely and checked value by value.

A YAML file maps environment ids (or ``default``) to hyperparameters: ``n_envs``,
``n_timesteps``, ``policy``, ``policy_kwargs``, ``env_kwargs``, ``normalize`` and the
algorithm's own arguments under their SB3 names. The zoo evaluates Python strings found in such
files (``policy_kwargs: "dict(net_arch=[64])"``); we never do: write mappings as YAML mappings.
Schedules are written ``lin_<value>`` (linear decay to 0), as in the zoo; ``activation_fn``
is a ``torch.nn`` class name (``ReLU``, ``Tanh``, ``nn.SiLU``).

Every value is checked against its type before anything is built
(:mod:`~sb3_synagent.common.schema`): the algorithm's arguments against the types of its
constructors' signatures, ``policy_kwargs`` against the policy class's, ``env_kwargs`` against
:class:`~sb3_synagent.envs.config.EnvConfig`, ``normalize`` against ``VecNormalize``'s. Numbers
written ``1e-3`` (a string to PyYAML) are numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from annotated_types import Gt, Le
from stable_baselines3.common.vec_env import VecNormalize
from torch import nn

from sb3_synagent.common.schema import (
    ConfigValueError,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    Probability,
    check_fields,
    check_value,
    signature_types,
)
from sb3_synagent.envs.config import EnvConfig

RUN_KEYS = {
    "n_envs",
    "backend",
    "n_timesteps",
    "policy",
    "policy_kwargs",
    "env_kwargs",
    "normalize",
    "normalize_kwargs",
}
Backend = Literal["mujoco", "warp"]
REFUSED = {"env_wrapper", "callback", "frame_stack", "vec_env_wrapper"}
_NOT_FROM_FILES = {
    "self",
    "policy",
    "env",
    "_init_setup_model",
    "seed",
    "device",
    "verbose",
    "tensorboard_log",
    "policy_kwargs",
    "supported_action_spaces",
    "support_multi_env",
    "monitor_wrapper",
    "teachers",  # objects, given by the stage that builds them (DAgger-PPO)
}
_POLICY_SKIP = {"self", "observation_space", "action_space", "lr_schedule"}

_UNIT = Annotated[float, Gt(0), Le(1)]
#: The allowed range of every numeric on-policy hyperparameter, whichever algorithm takes it
#: (SB3's signatures type them as plain numbers); a schedule ``lin_<x>`` is checked at ``x``.
BOUNDS: dict[str, Any] = {
    "n_steps": PositiveInt,
    "batch_size": PositiveInt,
    "n_epochs": PositiveInt,
    "gamma": _UNIT,
    "gae_lambda": Probability,
    "learning_rate": PositiveFloat,
    "clip_range": PositiveFloat,
    "clip_range_vf": PositiveFloat,
    "ent_coef": NonNegativeFloat,
    "vf_coef": NonNegativeFloat,
    "max_grad_norm": PositiveFloat,
    "target_kl": PositiveFloat,
    "rollout_threads": PositiveInt,
    "stats_window_size": PositiveInt,
}


def _inits(cls: type) -> list:
    return [
        c.__dict__["__init__"] for c in cls.__mro__ if "__init__" in c.__dict__ and c is not object
    ]


def algorithm_types(algo: type) -> dict[str, Any]:
    """The algorithm's constructor arguments a file may set -> their types (through its
    bases: keyword arguments a subclass passes on are typed by the base that takes them)."""
    return signature_types(*_inits(algo), skip=_NOT_FROM_FILES)


def _schedule(value: Any, where: str):
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            start = float(value[4:])
        except ValueError:
            raise ConfigValueError(f"{where} = {value!r}: not a schedule (lin_<number>)") from None
        return lambda progress: progress * start
    return value


def _activation(value: Any, where: str) -> Any:
    if not isinstance(value, str):
        return value
    name = value.removeprefix("nn.").removeprefix("torch.nn.")
    cls = getattr(nn, name, None)
    if not (isinstance(cls, type) and issubclass(cls, nn.Module)):
        choices = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU")
        raise ConfigValueError(
            f"{where} = {value!r}: not a torch.nn activation (e.g. {', '.join(choices)})"
        )
    return cls


def policy_kwargs(policy_cls: type, values: Any, source: str, where: str) -> dict[str, Any]:
    """``policy_kwargs`` checked against ``policy_cls``'s constructor (and its bases'), with
    ``activation_fn`` names turned into ``torch.nn`` classes."""
    if values is None:
        return {}
    if isinstance(values, str):
        raise ConfigValueError(
            f"{source}: field '{where}': write it as a YAML mapping, not a "
            "Python string (we never evaluate strings)"
        )
    values = dict(check_value(dict[str, Any], values, source, where))
    if "activation_fn" in values:
        values["activation_fn"] = _activation(
            values["activation_fn"], f"{source}: field '{where}.activation_fn'"
        )
    types = signature_types(*_inits(policy_cls), skip=_POLICY_SKIP)
    return check_fields(types, values, source, f"{where}.")


def normalize_kwargs(values: Any, source: str, where: str) -> dict[str, Any] | bool:
    """``normalize``: a bool, or ``VecNormalize``'s keyword arguments (checked)."""
    if isinstance(values, dict):
        types = signature_types(VecNormalize.__init__, skip={"self", "venv", "norm_obs_keys"})
        return check_fields(types, values, source, f"{where}.")
    return bool(check_value(bool, values, source, where))


@dataclass
class ZooEntry:
    """One entry of a zoo file, checked.

    :param name: the entry used (the environment id, or ``default``)
    :param raw: its values as written (saved in a run's ``config.json``)
    :param n_envs: environments (scenes, for the self-play ids)
    :param backend: the scenes' physics and terms: ``mujoco`` (C MuJoCo, numpy; the default
        and the reference) or ``warp`` (all scenes batched on MuJoCo Warp, on the run's
        device; ``pip install 'sb3-synagent[gpu]'``)
    :param n_timesteps: environment steps (0: not set in the file)
    :param policy: the policy alias
    :param policy_kwargs: the policy's arguments (checked, activation classes resolved)
    :param env_kwargs: environment options (checked against ``EnvConfig``)
    :param normalize: False, True or ``VecNormalize``'s arguments
    :param algo_kwargs: the algorithm's other arguments (checked, schedules built)
    :param gamma: the algorithm's discount (the file's, else its default); the observation
        normaliser's return statistics use it too
    """

    name: str
    raw: dict[str, Any]
    n_envs: int = 1
    backend: str = "mujoco"
    n_timesteps: int = 0
    policy: str = "MlpPolicy"
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    normalize: Any = False
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    gamma: float = 0.99

    def model_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for the algorithm's constructor besides policy, env and seed."""
        out = dict(self.algo_kwargs)
        if self.policy_kwargs:
            out["policy_kwargs"] = dict(self.policy_kwargs)
        return out


def read_zoo_file(path: str | Path) -> dict[str, Any]:
    """The file's mapping of entries (safe YAML)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of environment ids to hyperparameters")
    return data


def check_entry(raw: dict[str, Any], key: str, algo: type, source: str) -> ZooEntry:
    """The checked :class:`ZooEntry` of ``raw`` (entry ``key`` of ``source``) for ``algo``."""
    if not isinstance(raw, dict):
        raise ConfigValueError(f"{source}: field '{key}' must be a mapping of hyperparameters")
    types = algorithm_types(algo)
    entry = ZooEntry(key, dict(raw))
    aliases = getattr(algo, "policy_aliases", {})
    for name, value in raw.items():
        where = f"{key}.{name}"
        if name in REFUSED:
            raise ConfigValueError(
                f"{source}: field '{where}': not supported (the zoo "
                "evaluates it as Python code; we do not run code from "
                "configuration files)"
            )
        if name not in RUN_KEYS and name not in types:
            raise ConfigValueError(
                f"{source}: field '{where}' = {value!r}: unknown "
                f"hyperparameter for {algo.__name__} (known: "
                f"{', '.join(sorted(RUN_KEYS | set(types)))})"
            )
    if "n_envs" in raw:
        entry.n_envs = check_value(PositiveInt, raw["n_envs"], source, f"{key}.n_envs")
    if "backend" in raw:
        entry.backend = check_value(Backend, raw["backend"], source, f"{key}.backend")
    if "n_timesteps" in raw:
        entry.n_timesteps = int(
            check_value(NonNegativeInt, _int_like(raw["n_timesteps"]), source, f"{key}.n_timesteps")
        )
    if "policy" in raw:
        entry.policy = check_value(str, raw["policy"], source, f"{key}.policy")
        if entry.policy not in aliases:
            raise ConfigValueError(
                f"{source}: field '{key}.policy' = {entry.policy!r}: not "
                f"one of {', '.join(aliases)}"
            )
    if entry.policy in aliases:
        entry.policy_kwargs = policy_kwargs(
            aliases[entry.policy], raw.get("policy_kwargs"), source, f"{key}.policy_kwargs"
        )
    env_kwargs = raw.get("env_kwargs") or {}
    if isinstance(env_kwargs, str):
        raise ConfigValueError(
            f"{source}: field '{key}.env_kwargs': write it as a YAML "
            "mapping, not a Python string (we never evaluate strings)"
        )
    entry.env_kwargs = EnvConfig.check_values(env_kwargs, source, f"{key}.env_kwargs.")
    norm = raw.get("normalize_kwargs") or raw.get("normalize", False)
    entry.normalize = normalize_kwargs(norm, source, f"{key}.normalize")
    for name, value in raw.items():
        if name in RUN_KEYS:
            continue
        value = _schedule(value, f"{source}: field '{key}.{name}'")  # "lin_x": x a number
        if name in BOUNDS and value is not None:  # the number, or a schedule's start
            start = value(1.0) if callable(value) else value
            if not isinstance(start, bool):
                _check_bound(name, start, raw[name], source, f"{key}.{name}")
        entry.algo_kwargs[name] = check_value(types[name], value, source, f"{key}.{name}")
    entry.gamma = float(entry.algo_kwargs.get("gamma", _default(algo, "gamma", 0.99)))
    if isinstance(entry.normalize, dict) and "gamma" in entry.normalize:
        if float(entry.normalize["gamma"]) != entry.gamma:
            raise ConfigValueError(
                f"{source}: field '{key}.normalize.gamma' = {entry.normalize['gamma']}: differs "
                f"from the algorithm's gamma {entry.gamma}; the normaliser scales rewards by "
                "the algorithm's discounted return: leave it out (it follows gamma)"
            )
    return entry


def _check_bound(name: str, number: Any, value: Any, source: str, where: str) -> None:
    from sb3_synagent.common.schema import describe_type

    try:
        check_value(BOUNDS[name], number, source, where)
    except ConfigValueError:
        raise ConfigValueError(
            f"{source}: field '{where}' = {value!r}: expected {describe_type(BOUNDS[name])}"
        ) from None


def _default(algo: type, name: str, fallback: Any) -> Any:
    """The default of constructor argument ``name`` of ``algo`` (through its bases)."""
    import inspect

    for init in _inits(algo):
        p = inspect.signature(init).parameters.get(name)
        if p is not None and p.default is not inspect.Parameter.empty:
            return p.default
    return fallback


def _int_like(value: Any) -> Any:
    """``1e6`` (a float, or a string to PyYAML) as the integer it writes."""
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def load_entry(path: str | Path, env_id: str, algo: type) -> ZooEntry:
    """The checked entry for ``env_id`` (its own, else ``default``) of the file ``path``."""
    data = read_zoo_file(path)
    key = env_id if env_id in data else "default" if "default" in data else None
    if key is None:
        raise KeyError(
            f"{path}: no entry '{env_id}' and no 'default' (entries: {', '.join(map(str, data))})"
        )
    return check_entry(data[key] or {}, key, algo, str(path))
