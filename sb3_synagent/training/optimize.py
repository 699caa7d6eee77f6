"""Optuna sweeps over the zoo file's hyperparameters (``synagent train -optimize``).

Each trial trains from the file's entry with sampled hyperparameters; an evaluation callback
(:class:`~sb3_synagent.callbacks.evaluation.TrialEval`) tracks every clip from frame 0
``n_evaluations`` times during the trial and reports the mean episode return (the
environment's own rewards, deterministic actions) to Optuna, whose pruner stops poor trials
early. The trial's value is its last evaluation's return.
The study lives in an embedded SQLite file in the log folder unless ``storage`` names another
(any SQLAlchemy URL: several machines then share one study).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import optuna
from stable_baselines3.common.logger import Logger

from sb3_synagent.callbacks.evaluation import TrialEval
from sb3_synagent.envs.registry import scene_config
from sb3_synagent.training.run import ALGOS, make_env, resolve_paths
from sb3_synagent.training.zoo import load_entry


def sample_mappo(trial: optuna.Trial) -> dict[str, Any]:
    """PPO/MAPPO hyperparameters, CPU-sized (minibatches and rollouts small)."""
    n_steps = trial.suggest_categorical("n_steps", [16, 32, 64, 128])
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        "n_steps": n_steps,
        "batch_size": trial.suggest_categorical("batch_size", [16, 32, 64]),
        "n_epochs": trial.suggest_int("n_epochs", 1, 10),
        "gamma": trial.suggest_categorical("gamma", [0.95, 0.98, 0.99]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98]),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True),
    }


SAMPLERS = {"tpe": optuna.samplers.TPESampler, "random": optuna.samplers.RandomSampler}
PRUNERS: dict[str, Callable[[], optuna.pruners.BasePruner]] = {
    "median": lambda: optuna.pruners.MedianPruner(n_startup_trials=1),
    "halving": optuna.pruners.SuccessiveHalvingPruner,
    "none": optuna.pruners.NopPruner,
}


def optimize(
    algo: str,
    env_id: str,
    conf: str | Path,
    n_trials: int,
    n_timesteps: int,
    log_folder: str | Path = "logs",
    n_jobs: int = 1,
    sampler: str = "tpe",
    pruner: str = "median",
    storage: str | None = None,
    study_name: str | None = None,
    seed: int = 0,
    env_overrides: dict | None = None,
    n_evaluations: int = 4,
    device: str = "cpu",
) -> optuna.Study:
    """Run ``n_trials`` trials (added to the study if it exists) and return the study.

    :param n_evaluations: evaluations per trial (every ``n_timesteps // n_evaluations`` steps),
        the points where the pruner may stop it
    :param device: the torch device of every trial's policy"""
    if n_evaluations < 1 or n_timesteps // n_evaluations < 1:
        raise ValueError(
            f"n_evaluations must be between 1 and the trial's {n_timesteps} "
            f"steps, got {n_evaluations}"
        )
    if sampler not in SAMPLERS:
        raise KeyError(f"unknown sampler '{sampler}'; known: {', '.join(SAMPLERS)}")
    if pruner not in PRUNERS:
        raise KeyError(f"unknown pruner '{pruner}'; known: {', '.join(PRUNERS)}")
    cls = ALGOS[algo]
    entry = load_entry(conf, env_id, cls)
    base = entry.model_kwargs()
    env_kwargs = resolve_paths({**entry.env_kwargs, **(env_overrides or {})})
    scene_config(env_id, **env_kwargs)  # every option checked before the study is made
    log_folder = Path(log_folder)
    log_folder.mkdir(parents=True, exist_ok=True)
    storage = storage or f"sqlite:///{(log_folder / 'optuna.db').resolve()}"
    study = optuna.create_study(
        study_name=study_name or f"{algo}_{env_id.replace('/', '_')}",
        storage=storage,
        load_if_exists=True,
        direction="maximize",
        sampler=SAMPLERS[sampler](seed=seed),
        pruner=PRUNERS[pruner](),
    )

    def objective(trial: optuna.Trial) -> float:
        hp = {**base, **sample_mappo(trial)}
        gamma = float(hp.get("gamma", entry.gamma))  # the trial's discount, its normaliser's too
        env = make_env(
            env_id, entry.n_envs, env_kwargs, seed + trial.number, entry.normalize, gamma
        )
        evaluation = TrialEval(trial, env_id, env_kwargs, n_timesteps // n_evaluations)
        try:
            model = cls(entry.policy, env, seed=seed + trial.number, device=device, **hp)
            model.set_logger(Logger(None, []))  # no files; Optuna's storage keeps the results
            model.learn(n_timesteps, callback=evaluation)
            return evaluation.last
        finally:
            evaluation.close()
            env.close()

    study.optimize(objective, n_trials=n_trials, n_jobs=n_jobs)
    return study
