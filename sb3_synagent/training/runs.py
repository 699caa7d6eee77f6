"""Reading a finished run folder back: its settings and its policy, without unpickling.

SB3's ``load`` rebuilds a model from cloudpickled objects stored in the zip. Here the policy is
rebuilt from the run's ``config.json`` (policy alias and ``policy_kwargs``) and the spaces of
the environment it will act in, and only the weights (``policy.pth``) are read, with
``torch.load(weights_only=True)``; observation statistics come from ``vecnormalize.npz``.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy

from sb3_synagent.callbacks.checkpoint import MODEL, STATS, latest_checkpoint
from sb3_synagent.envs.config import ActionConvention
from sb3_synagent.training import pretrained
from sb3_synagent.training.run import ALGOS, check_physics
from sb3_synagent.training.zoo import policy_kwargs


@dataclass
class RunInfo:
    """A run folder's ``config.json``, read and checked.

    :param model: the model zip asked for (``--model RUN/checkpoints/step_.../model.zip``), or
        None for the run's own choice (:meth:`model_path` fills it in once resolved)
    """

    root: Path
    algo: str
    env_id: str
    env_kwargs: dict[str, Any]
    entry: dict[str, Any]
    normalized: bool = False
    model: Path | None = None

    @classmethod
    def read(cls, path: str | Path) -> RunInfo:
        """From a run folder, or a model zip inside one (``final.zip``, a checkpoint's
        ``model.zip``), or a shipped model (``pretrained:<name>``)."""
        path = pretrained.resolve(path)
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such run folder or model file")
        start = path if path.is_dir() else path.parent
        for root in (start, *list(start.parents)[:3]):
            if (root / "config.json").exists():
                break
        else:
            raise FileNotFoundError(
                f"{path}: no config.json here or above; give the run "
                "folder made by 'synagent train' or 'synagent stage1'"
            )
        conf = root / "config.json"
        try:
            raw = json.loads(conf.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{conf}: not JSON ({exc})") from None
        for key in ("algo", "env_id", "entry"):
            if key not in raw:
                raise KeyError(f"{conf}: field '{key}' missing")
        check_physics(conf, raw)
        if raw["algo"] not in ALGOS:
            raise ValueError(
                f"{conf}: field 'algo' is '{raw['algo']}', not one of {', '.join(ALGOS)}"
            )
        entry = dict(raw["entry"])
        normalized = bool(
            raw.get("normalize", entry.get("normalize_kwargs") or entry.get("normalize", False))
        )
        return cls(
            root,
            raw["algo"],
            raw["env_id"],
            dict(raw.get("env_kwargs", {})),
            entry,
            normalized,
            path if path.is_file() else None,
        )

    def model_path(self) -> Path:
        """The zip asked for, else ``final.zip``, else the newest complete checkpoint's."""
        if self.model is not None:
            return self.model
        if (self.root / pretrained.WEIGHTS).exists():
            return self.root / pretrained.WEIGHTS
        if (self.root / "final.zip").exists():
            return self.root / "final.zip"
        folder = latest_checkpoint(self.root)
        if folder is None:
            raise FileNotFoundError(
                f"{self.root}: neither final.zip nor a complete "
                "checkpoint (the run has not saved a model yet)"
            )
        self.model = folder / MODEL  # verified once (hashing the files): keep the answer
        return self.model

    def action_convention(self) -> ActionConvention:
        """How the run's actions map to PD targets (its scene's action mode and scales; a
        shipped model's options name no dataset, which the mapping does not depend on)."""
        from sb3_synagent.envs.registry import scene_config

        kwargs = {"dataset": "", **self.env_kwargs}
        return ActionConvention.of(scene_config(self.env_id, **kwargs))

    def normalizer_path(self) -> Path | None:
        """The observation statistics that go with :meth:`model_path` (the ``vecnormalize.npz``
        beside it), None for a run trained without normalisation; a normalised run whose file
        is missing is an error naming the file."""
        if not self.normalized:
            return None
        path = self.model_path().parent / STATS
        if not path.exists():
            raise FileNotFoundError(
                f"{path}: missing; {self.root} was trained with "
                "normalize: true and its policy needs these statistics"
            )
        return path


def read_weights(model_zip: str | Path) -> dict[str, torch.Tensor]:
    """The policy's state dict in an SB3 model zip (tensors only, ``weights_only=True``), or
    in a shipped model's ``policy.npz`` (plain arrays)."""
    if Path(model_zip).suffix == ".npz":
        try:
            with np.load(model_zip, allow_pickle=False) as z:
                return {k: torch.from_numpy(z[k].copy()) for k in z.files}
        except (OSError, ValueError) as exc:
            raise ValueError(f"{model_zip}: not a readable weights file ({exc})") from None
    try:
        with zipfile.ZipFile(model_zip) as z:
            if "policy.pth" not in z.namelist():
                raise KeyError(f"{model_zip}: field 'policy.pth' missing; not an SB3 model file")
            data = z.read("policy.pth")
    except (zipfile.BadZipFile, OSError) as exc:
        raise ValueError(f"{model_zip}: not a readable model zip ({exc})") from None
    try:
        return torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises several kinds for a bad file
        raise ValueError(
            f"{model_zip}: policy.pth is not a tensor file readable with "
            f"weights_only=True ({type(exc).__name__}: {exc})"
        ) from None


def build_policy(
    info: RunInfo,
    observation_space: spaces.Space,
    action_space: spaces.Space,
    model_zip: str | Path | None = None,
) -> BasePolicy:
    """The run's policy for these spaces with its trained weights."""
    algo: Any = ALGOS[info.algo]
    alias = info.entry.get("policy", "MlpPolicy")
    if alias not in algo.policy_aliases:
        raise KeyError(
            f"{info.root / 'config.json'}: policy '{alias}' is not one of "
            f"{', '.join(algo.policy_aliases)}"
        )
    kwargs = policy_kwargs(
        algo.policy_aliases[alias],
        info.entry.get("policy_kwargs"),
        str(info.root / "config.json"),
        "entry.policy_kwargs",
    )
    policy = algo.policy_aliases[alias](observation_space, action_space, lambda _: 0.0, **kwargs)
    policy.load_state_dict(read_weights(model_zip or info.model_path()))
    return policy


def actor_from_run(run: str | Path, env, name: str | None = None, device: str = "auto"):
    """A :class:`~sb3_synagent.eval.actors.PolicyActor` of the run's policy for scene ``env``
    (a ``CoopManipulationEnv``): Dict observations for a self-play run, the agent's own for a
    one-agent run (applied to each agent on its own when the scene has more), every agent's
    joined for a centralised run (``SynAgent/PairImitationCentral-v0``); a run of another
    action mode or scale than the scene's has its actions converted to the scene's; the
    policy acts on ``device``."""
    from sb3_synagent.envs.joint import tiled
    from sb3_synagent.envs.registry import GYM_IDS, SCENES
    from sb3_synagent.eval.actors import PolicyActor
    from sb3_synagent.policies.frozen import ObsNormalizer
    from sb3_synagent.wrappers.selfplay import slot_space

    info = RunInfo.read(run)
    agent = env.possible_agents[0]
    act = env.action_space(agent)
    if info.env_id in GYM_IDS:
        n = SCENES[info.env_id]["n_agents"]
        obs_space, key = env.observation_space(agent), ""
        if n > 1:  # one action for all agents
            obs_space, act = tiled(obs_space, n), tiled(act, n)
    else:
        obs_space, key = slot_space(env), "obs"
    from sb3_synagent.training.devices import resolve_device

    policy = build_policy(info, obs_space, act).to(resolve_device(device))
    stats = info.normalizer_path()
    normalizer = ObsNormalizer.load(stats, key) if stats is not None else None
    own = info.action_convention()
    convention = None if own == env.action_convention() else own
    return PolicyActor(policy, normalizer, name or f"{info.algo} {info.root.name}", convention)
