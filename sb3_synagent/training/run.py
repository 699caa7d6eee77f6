"""One training run: environment from its id, algorithm from the zoo file, a run folder.

The run folder (``<log_folder>/<algo>/<env>_<n>``, the number taken atomically, so runs
started together never share one) holds ``config.json`` (the entry used, as written, and the
resolved settings; dataset paths absolute), ``provenance.json`` (seed, command, package
version, git revision), ``checkpoints/`` (resumable after a kill), ``progress.csv`` (and
TensorBoard event files), and at the end ``vecnormalize.npz`` (when normalised) and
``final.zip``. Every value is checked before the folder is made. Ctrl-C saves a checkpoint and
raises :class:`TrainingInterrupted`, which says where it is.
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
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

from sb3_synagent.algos import MAPPO, DAggerPPO
from sb3_synagent.callbacks.checkpoint import (
    STATS,
    ResumableCheckpoint,
    find_vecnormalize,
    resume,
    save_checkpoint,
    save_stats,
)
from sb3_synagent.callbacks.evaluation import ImitationEval
from sb3_synagent.callbacks.logging import EpisodeTerms
from sb3_synagent.common.io import as_json, atomic_write_json
from sb3_synagent.common.provenance import provenance
from sb3_synagent.envs import SCENES
from sb3_synagent.envs.config import EnvConfig
from sb3_synagent.envs.registry import GYM_IDS, scene_config
from sb3_synagent.sim.scene import LEGACY_PHYSICS
from sb3_synagent.training.devices import resolve_device
from sb3_synagent.training.zoo import ZooEntry, load_entry
from sb3_synagent.wrappers import make_selfplay_env

ALGOS = {"ppo": PPO, "mappo": MAPPO, "dagger": DAggerPPO}


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during training: a checkpoint was saved; ``run_dir`` and ``checkpoint`` say
    where (continue with ``--resume``)."""

    def __init__(self, run_dir: Path, checkpoint: Path):
        super().__init__(
            f"interrupted: checkpoint saved in {checkpoint}; continue the run "
            f"with --resume {run_dir}"
        )
        self.run_dir, self.checkpoint = run_dir, checkpoint


class TqdmProgress(BaseCallback):
    """A progress bar over the run's environment steps."""

    def __init__(self, total: int):
        super().__init__()
        self.total = total
        self.bar: Any = None

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(
            total=self.total,
            initial=self.model.num_timesteps,
            unit="step",
            desc="train",
            file=sys.stderr,
        )

    def _on_step(self) -> bool:
        self.bar.update(self.model.num_timesteps - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


def make_env(
    env_id: str,
    n_envs: int,
    env_kwargs: dict,
    seed: int,
    normalize: Any,
    gamma: float | None = None,
    backend: str = "mujoco",
    device: str = "cpu",
) -> VecEnv:
    """The VecEnv of ``env_id``: the self-play one for several agents, else ``n_envs``
    copies of the Gymnasium env; normalised (``normalize``: True or ``VecNormalize``'s
    arguments) with the algorithm's discount ``gamma`` for the return statistics (a
    ``normalize.gamma`` that differs from it is refused). ``backend`` ``warp``: the scenes
    batched on MuJoCo Warp on ``device`` (self-play ids only)."""
    if normalize and gamma is not None and isinstance(normalize, dict):
        if "gamma" in normalize and float(normalize["gamma"]) != float(gamma):
            raise ValueError(
                f"field 'normalize.gamma' = {normalize['gamma']}: differs from the algorithm's "
                f"gamma {gamma}; the reward scale is the algorithm's discounted return, so "
                "leave normalize.gamma out (it follows gamma)"
            )
    if env_id not in SCENES:
        raise KeyError(f"unknown environment id '{env_id}'; known: {', '.join(SCENES)}")
    vec: VecEnv
    if backend != "mujoco" and env_id in GYM_IDS:
        raise ValueError(
            f"backend '{backend}': {env_id} is a one-agent Gymnasium id; the warp backend batches "
            "the self-play scenes (use SynAgent/DuoImitation-v0 ... or backend 'mujoco')"
        )
    if env_id in GYM_IDS:
        import gymnasium as gym

        vec = DummyVecEnv([functools.partial(gym.make, env_id, **env_kwargs)] * n_envs)
        vec.seed(seed)
        vec = VecMonitor(vec)
        keys = None
    else:
        vec = make_selfplay_env(env_id, n_envs, env_kwargs, seed, backend=backend, device=device)
        keys = ["obs"]
    if normalize:
        kwargs = dict(normalize) if isinstance(normalize, dict) else {}
        if gamma is not None:
            kwargs["gamma"] = float(gamma)
        vec = VecNormalize(vec, norm_obs_keys=keys, **kwargs)
    return vec


def resolve_paths(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``env_kwargs`` with the dataset folder made absolute (a run is read from anywhere)."""
    out = dict(env_kwargs)
    if isinstance(out.get("dataset"), (str, Path)):
        out["dataset"] = str(Path(out["dataset"]).expanduser().resolve())
    return out


def new_run_dir(log_folder: Path, algo: str, env_id: str) -> Path:
    """``<log_folder>/<algo>/<env>_<n>`` with the next free ``n``, created atomically: two
    runs started at once get two numbers."""
    base = log_folder / algo
    base.mkdir(parents=True, exist_ok=True)
    stem = env_id.replace("/", "_")
    n = 1 + max(
        [
            int(p.name.rsplit("_", 1)[1])
            for p in base.glob(f"{stem}_*")
            if p.name.rsplit("_", 1)[1].isdigit()
        ]
        or [0]
    )
    while True:
        run = base / f"{stem}_{n}"
        try:
            run.mkdir()
            return run
        except FileExistsError:
            n += 1


def check_physics(conf_path: Path, config: dict[str, Any]) -> None:
    """Refuse a run (its ``config.json`` read into ``config``) trained under other physics
    than this version simulates for its settings: its policy would meet other dynamics and
    act on them without a word. A run without a record was made before 0.3.0."""
    stored = config.get("physics", LEGACY_PHYSICS)
    kwargs = {"dataset": "", **config.get("env_kwargs", {})}  # a shipped model names none
    now = scene_config(config["env_id"], **kwargs).physics()
    if stored != now:
        diff = sorted(k for k in set(stored) | set(now) if stored.get(k) != now.get(k))
        shown = "; ".join(f"{k}: {stored.get(k)!r} here, {now.get(k)!r} now" for k in diff)
        made = "" if "physics" in config else " (it has no record: it was made before 0.3.0)"
        raise ValueError(
            f"{conf_path}: field 'physics': this run was trained under other physics than "
            f"this version of sb3-synagent simulates{made} ({shown}); a policy does not carry "
            "over to another physics step. Retrain it with this version, or use the version "
            "that made it"
        )


def _stored_entry(run_dir: Path, entry: ZooEntry, conf: str | Path) -> dict:
    """The run's ``config.json``, refusing a ``conf`` whose entry differs from the one the run
    was started with (the run keeps its settings)."""
    config = json.loads((run_dir / "config.json").read_text())
    check_physics(run_dir / "config.json", config)
    if config.get("entry") != entry.raw:
        old, new = config.get("entry", {}), entry.raw
        diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        shown = "; ".join(f"{k}: {old.get(k)!r} -> {new.get(k)!r}" for k in diff[:5])
        raise ValueError(
            f"{conf}: its entry '{entry.name}' differs from the one "
            f"{run_dir} was started with ({shown}); resume with the same file, "
            "or start a new run"
        )
    return config


def train(
    algo: str,
    env_id: str,
    conf: str | Path,
    n_timesteps: int | None = None,
    seed: int = 0,
    log_folder: str | Path = "logs",
    resume_run: str | Path | None = None,
    save_freq: int | None = None,
    progress: bool = True,
    env_overrides: dict[str, Any] | None = None,
    run_dir: str | Path | None = None,
    eval_freq: int | None = None,
    init: Callable[[Any], None] | None = None,
    callbacks: Sequence[BaseCallback] = (),
    model_kwargs: dict[str, Any] | None = None,
    device: str = "auto",
) -> Path:
    """Train (or, with ``resume_run``, continue) and return the run folder.

    :param env_overrides: environment options over the file's ``env_kwargs`` (with
        ``resume_run`` they must be the ones the run was started with, or none)
    :param run_dir: the run folder (default: a new numbered one under ``log_folder``)
    :param eval_freq: evaluate every clip from frame 0 this often (``evaluations.csv``)
    :param init: called with the new model before training (e.g. to load weights)
    :param model_kwargs: constructor arguments that are objects, not file values (DAgger-PPO's
        ``teachers``)
    :param device: the torch device of the policy and its updates (``auto``, ``cpu``,
        ``cuda[:N]``: :func:`~sb3_synagent.training.devices.resolve_device`; a resumed run may
        move)
    """
    if algo not in ALGOS:
        raise KeyError(f"unknown algorithm '{algo}'; known: {', '.join(ALGOS)}")
    device = resolve_device(device)
    cls = ALGOS[algo]
    entry = load_entry(conf, env_id, cls)
    total = int(n_timesteps or entry.n_timesteps)
    if total < 1:
        raise ValueError(f"{conf}: no n_timesteps for {env_id} (set it there or pass -n)")
    overrides = EnvConfig.check_values(dict(env_overrides or {}), "environment options")
    given = resolve_paths({**entry.env_kwargs, **overrides})
    if resume_run is not None:
        env_kwargs = _stored_entry(Path(resume_run), entry, conf)["env_kwargs"]
        if env_overrides and as_json(given) != env_kwargs:
            raise ValueError(
                f"environment options {sorted(env_overrides)} given with "
                f"--resume differ from those {resume_run} was started with (it keeps them; "
                "start a new run to change them)"
            )
    else:
        env_kwargs = given
    physics = scene_config(env_id, **env_kwargs).physics()  # every option checked first
    env = make_env(
        env_id, entry.n_envs, env_kwargs, seed, entry.normalize, entry.gamma, entry.backend, device
    )
    model = cls(
        entry.policy, env, seed=seed, device=device, **entry.model_kwargs(), **(model_kwargs or {})
    )
    if resume_run is not None:
        run_dir = Path(resume_run)
        resume(model, run_dir)
    else:
        if run_dir is None:
            run_dir = new_run_dir(Path(log_folder), algo, env_id)
        run_dir = Path(run_dir)
        if (run_dir / "config.json").exists():
            raise FileExistsError(
                f"{run_dir} already holds a run; continue it with --resume or choose another folder"
            )
        run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_json(
            run_dir / "config.json",
            {
                "algo": algo,
                "env_id": env_id,
                "conf": str(Path(conf).resolve()),
                "entry": entry.raw,
                "n_envs": entry.n_envs,
                "n_timesteps": total,
                "env_kwargs": env_kwargs,
                "physics": physics,
                "normalize": bool(entry.normalize),
                "dataset_as_written": (env_overrides or {}).get(
                    "dataset", entry.env_kwargs.get("dataset")
                ),
                "seed": seed,
            },
        )
        atomic_write_json(run_dir / "provenance.json", provenance(seed=seed))
        if init is not None:
            init(model)
    _learn(
        model,
        run_dir,
        env_id,
        env_kwargs,
        total,
        save_freq,
        eval_freq,
        progress,
        callbacks,
        resumed=resume_run is not None,
    )
    norm = find_vecnormalize(env)
    if norm is not None:
        save_stats(norm, run_dir / STATS)  # before final.zip: final.zip present = both there
    model.save(run_dir / "final.zip")
    env.close()
    return run_dir


def _learn(
    model,
    run_dir: Path,
    env_id: str,
    env_kwargs: dict,
    total: int,
    save_freq: int | None,
    eval_freq: int | None,
    progress: bool,
    callbacks: Sequence[BaseCallback],
    resumed: bool,
) -> None:
    model.set_logger(configure(str(run_dir), ["csv", "tensorboard"]))
    every = save_freq or max(total // 10, 1)
    checkpoints = ResumableCheckpoint(run_dir, every)
    chain: list[BaseCallback] = [checkpoints, EpisodeTerms(), *callbacks]
    if eval_freq:
        chain.append(ImitationEval(env_id, env_kwargs, eval_freq, run_dir))
    if progress:
        chain.append(TqdmProgress(total))
    remaining = max(total - model.num_timesteps, 0)
    try:
        model.learn(remaining, callback=CallbackList(chain), reset_num_timesteps=not resumed)
    except KeyboardInterrupt as exc:
        if isinstance(exc, TrainingInterrupted):
            raise
        checkpoints.rewind()  # saved as at the rollout's start: a resumed run keeps its rounds
        checkpoint = save_checkpoint(model, run_dir)
        raise TrainingInterrupted(run_dir, checkpoint) from None
