"""One training run: environment from its id, algorithm from the zoo file, a run folder.

The run folder (``<log_folder>/<algo>/<env>_<n>``) holds ``config.json`` (the entry used, as
written, and the resolved settings), ``provenance.json`` (seed, command, package version, git
revision), ``checkpoints/`` (resumable after a kill), ``progress.csv`` (and TensorBoard event
files) and ``final.zip``.
"""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

from sb3_synagent.algos import MAPPO
from sb3_synagent.callbacks.checkpoint import ResumableCheckpoint, resume
from sb3_synagent.callbacks.evaluation import ImitationEval
from sb3_synagent.common.io import atomic_write_json
from sb3_synagent.common.provenance import provenance
from sb3_synagent.envs import SCENES
from sb3_synagent.envs.registry import GYM_IDS
from sb3_synagent.training.zoo import load_hyperparams
from sb3_synagent.wrappers import make_selfplay_env

ALGOS = {"ppo": PPO, "mappo": MAPPO}


class TqdmProgress(BaseCallback):
    """A progress bar over the run's environment steps."""

    def __init__(self, total: int):
        super().__init__()
        self.total = total
        self.bar = None

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, initial=self.model.num_timesteps, unit="step",
                        desc="train", file=sys.stderr)

    def _on_step(self) -> bool:
        self.bar.update(self.model.num_timesteps - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


def make_env(env_id: str, n_envs: int, env_kwargs: dict, seed: int, normalize: Any):
    """The VecEnv of ``env_id``: the self-play one for several agents, else ``n_envs``
    copies of the Gymnasium env."""
    if env_id not in SCENES:
        raise KeyError(f"unknown environment id '{env_id}'; known: {', '.join(SCENES)}")
    if env_id in GYM_IDS:
        import gymnasium as gym

        vec = DummyVecEnv([functools.partial(gym.make, env_id, **env_kwargs)] * n_envs)
        vec.seed(seed)
        vec = VecMonitor(vec)
        keys = None
    else:
        vec = make_selfplay_env(env_id, n_envs, env_kwargs, seed)
        keys = ["obs"]
    if normalize:
        kwargs = dict(normalize) if isinstance(normalize, dict) else {}
        vec = VecNormalize(vec, norm_obs_keys=keys, **kwargs)
    return vec


def split_settings(hp: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(run settings, algorithm arguments)`` of a zoo entry: the run's ``n_envs``,
    ``n_timesteps``, ``env_kwargs``, ``normalize`` (its kwargs, or a bool) and ``policy``."""
    hp = dict(hp)
    hp.pop("_entry", None)
    hp.pop("_raw", None)
    run = {"n_envs": int(hp.pop("n_envs", 1)), "n_timesteps": int(hp.pop("n_timesteps", 0)),
           "env_kwargs": dict(hp.pop("env_kwargs", {}) or {}),
           "policy": hp.pop("policy", "MlpPolicy")}
    normalize = hp.pop("normalize", False)
    run["normalize"] = hp.pop("normalize_kwargs", None) or normalize
    return run, hp


def _new_run_dir(log_folder: Path, algo: str, env_id: str) -> Path:
    base = log_folder / algo
    stem = env_id.replace("/", "_")
    n = 1 + max([int(p.name.rsplit("_", 1)[1]) for p in base.glob(f"{stem}_*")
                 if p.name.rsplit("_", 1)[1].isdigit()] or [0])
    run = base / f"{stem}_{n}"
    run.mkdir(parents=True)
    return run


def train(algo: str, env_id: str, conf: str | Path, n_timesteps: int | None = None,
          seed: int = 0, log_folder: str | Path = "logs", resume_run: str | Path | None = None,
          save_freq: int | None = None, progress: bool = True,
          env_overrides: dict[str, Any] | None = None, run_dir: str | Path | None = None,
          eval_freq: int | None = None, init: Callable[[Any], None] | None = None,
          callbacks: Sequence[BaseCallback] = ()) -> Path:
    """Train (or, with ``resume_run``, continue) and return the run folder.

    :param env_overrides: environment options over the file's ``env_kwargs`` (a resumed run
        keeps the ones it was started with)
    :param run_dir: the run folder (default: a new numbered one under ``log_folder``)
    :param eval_freq: evaluate every clip from frame 0 this often (``evaluations.csv``)
    :param init: called with the new model before training (e.g. to load weights)
    """
    if algo not in ALGOS:
        raise KeyError(f"unknown algorithm '{algo}'; known: {', '.join(ALGOS)}")
    cls = ALGOS[algo]
    hp = load_hyperparams(conf, env_id, cls)
    raw = hp["_raw"]
    run, hp = split_settings(hp)
    n_envs, policy = run["n_envs"], run["policy"]
    env_kwargs = {**run["env_kwargs"], **(env_overrides or {})}
    if resume_run is not None:
        env_kwargs = json.loads((Path(resume_run) / "config.json").read_text())["env_kwargs"]
    total = int(n_timesteps or run["n_timesteps"])
    if total < 1:
        raise ValueError(f"{conf}: no n_timesteps for {env_id} (set it there or pass -n)")
    env = make_env(env_id, n_envs, env_kwargs, seed, run["normalize"])
    if resume_run is not None:
        run_dir = Path(resume_run)
        model = resume(cls(policy, env, seed=seed, device="cpu", **hp), run_dir)
    else:
        run_dir = _new_run_dir(Path(log_folder), algo, env_id) if run_dir is None else Path(
            run_dir)
        if (run_dir / "config.json").exists():
            raise FileExistsError(f"{run_dir} already holds a run; continue it with --resume "
                                  "or choose another folder")
        run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_json(run_dir / "config.json", {
            "algo": algo, "env_id": env_id, "conf": str(conf), "entry": raw,
            "n_envs": n_envs, "n_timesteps": total, "env_kwargs": env_kwargs, "seed": seed})
        atomic_write_json(run_dir / "provenance.json", provenance(seed=seed))
        model = cls(policy, env, seed=seed, device="cpu", **hp)
        if init is not None:
            init(model)
    model.set_logger(configure(str(run_dir), ["csv", "tensorboard"]))
    every = save_freq or max(total // 10, 1)
    chain: list[BaseCallback] = [ResumableCheckpoint(run_dir, every), *callbacks]
    if eval_freq:
        chain.append(ImitationEval(env_id, env_kwargs, eval_freq, run_dir))
    if progress:
        chain.append(TqdmProgress(total))
    remaining = max(total - model.num_timesteps, 0)
    model.learn(remaining, callback=CallbackList(chain), reset_num_timesteps=resume_run is None)
    model.save(run_dir / "final.zip")
    env.close()
    return run_dir
