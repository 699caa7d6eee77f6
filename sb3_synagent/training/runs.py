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

import torch
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy

from sb3_synagent.training.run import ALGOS


@dataclass
class RunInfo:
    """A run folder's ``config.json``, read and checked."""

    root: Path
    algo: str
    env_id: str
    env_kwargs: dict[str, Any]
    entry: dict[str, Any]

    @classmethod
    def read(cls, path: str | Path) -> RunInfo:
        """From a run folder, or a model zip inside one (``final.zip``, ``checkpoints/...``)."""
        path = Path(path)
        root = path if path.is_dir() else path.parent
        for candidate in (root, root.parent):
            if (candidate / "config.json").exists():
                root = candidate
                break
        else:
            raise FileNotFoundError(f"{path}: no config.json here or above; give the run "
                                    "folder made by 'synagent train' or 'synagent stage1'")
        conf = root / "config.json"
        raw = json.loads(conf.read_text())
        for key in ("algo", "env_id", "entry"):
            if key not in raw:
                raise KeyError(f"{conf}: field '{key}' missing")
        if raw["algo"] not in ALGOS:
            raise ValueError(f"{conf}: field 'algo' is '{raw['algo']}', not one of "
                             f"{', '.join(ALGOS)}")
        return cls(root, raw["algo"], raw["env_id"], dict(raw.get("env_kwargs", {})),
                   dict(raw["entry"]))

    def model_path(self) -> Path:
        for rel in ("final.zip", "checkpoints/last.zip"):
            if (self.root / rel).exists():
                return self.root / rel
        raise FileNotFoundError(f"{self.root}: neither final.zip nor checkpoints/last.zip")

    def normalizer_path(self) -> Path | None:
        path = self.root / "checkpoints" / "vecnormalize.npz"
        return path if path.exists() else None


def read_weights(model_zip: str | Path) -> dict[str, torch.Tensor]:
    """The policy's state dict in an SB3 model zip (tensors only, ``weights_only=True``)."""
    with zipfile.ZipFile(model_zip) as z:
        if "policy.pth" not in z.namelist():
            raise KeyError(f"{model_zip}: field 'policy.pth' missing; not an SB3 model file")
        return torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu",
                          weights_only=True)


def build_policy(info: RunInfo, observation_space: spaces.Space, action_space: spaces.Space,
                 model_zip: str | Path | None = None) -> BasePolicy:
    """The run's policy for these spaces with its trained weights."""
    algo = ALGOS[info.algo]
    alias = info.entry.get("policy", "MlpPolicy")
    if alias not in algo.policy_aliases:
        raise KeyError(f"{info.root / 'config.json'}: policy '{alias}' is not one of "
                       f"{', '.join(algo.policy_aliases)}")
    kwargs = dict(info.entry.get("policy_kwargs") or {})
    policy = algo.policy_aliases[alias](observation_space, action_space, lambda _: 0.0,
                                        **kwargs)
    policy.load_state_dict(read_weights(model_zip or info.model_path()))
    return policy


def actor_from_run(run: str | Path, env, name: str | None = None):
    """A :class:`~sb3_synagent.eval.actors.PolicyActor` of the run's policy for scene ``env``
    (a ``CoopManipulationEnv``): Dict observations for a self-play run, the agent's own for a
    one-agent run (applied to each agent on its own when the scene has more)."""
    from sb3_synagent.eval.actors import ObsNormalizer, PolicyActor
    from sb3_synagent.envs.registry import GYM_IDS
    from sb3_synagent.wrappers.selfplay import slot_space

    info = RunInfo.read(run)
    agent = env.possible_agents[0]
    act = env.action_space(agent)
    if info.env_id in GYM_IDS:
        obs_space, key = env.observation_space(agent), ""
    else:
        obs_space, key = slot_space(env), "obs"
    policy = build_policy(info, obs_space, act)
    stats = info.normalizer_path()
    normalizer = ObsNormalizer.load(stats, key) if stats is not None else None
    return PolicyActor(policy, normalizer, name or f"{info.algo} {info.root.name}")
