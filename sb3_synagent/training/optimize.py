"""Optuna sweeps over the zoo file's hyperparameters (``synagent train -optimize``).

Each trial trains from the file's entry with sampled hyperparameters; an evaluation callback
(:class:`~sb3_synagent.callbacks.evaluation.TrialEval`) tracks every clip from frame 0
``n_evaluations`` times during the trial and reports the mean episode return (the
environment's own rewards, deterministic actions) to Optuna, whose pruner stops poor trials
early. The trial's value is its last evaluation's return.
The study lives in an embedded SQLite file in the log folder unless ``storage`` names another
(any SQLAlchemy URL: with a database server, e.g. PostgreSQL,
``postgresql+psycopg://user@host/db`` with the ``postgres`` extra, several workers on several
machines share one study). Every worker's trials send Optuna heartbeats (``heartbeat``
seconds apart): a trial whose worker died (killed, its machine lost) stops beating and is
marked failed by the next trial any worker starts once ``grace`` seconds have passed, so a
study never waits on a dead trial. ``max_total_trials`` bounds the study's finished trials
over all workers (rl-zoo's option of that name): each worker stops once the study has that
many. Every trial records the ``host`` and ``pid`` that ran it.
"""

from __future__ import annotations

import os
import socket
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import optuna
from stable_baselines3.common.logger import Logger

from sb3_synagent.callbacks.evaluation import TrialEval
from sb3_synagent.envs.registry import scene_config
from sb3_synagent.training.devices import resolve_device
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
    device: str = "auto",
    heartbeat: int = 60,
    max_total_trials: int | None = None,
) -> optuna.Study:
    """Run ``n_trials`` trials (added to the study if it exists) and return the study.

    :param n_evaluations: evaluations per trial (every ``n_timesteps // n_evaluations`` steps),
        the points where the pruner may stop it
    :param device: the torch device of every trial's policy
    :param heartbeat: seconds between a running trial's heartbeats (0: none); a trial silent
        for twice that is failed by the next trial started
    :param max_total_trials: stop once the study holds this many finished (complete or
        pruned) trials, counting every worker's (None: ``n_trials`` here, whatever others do)"""
    if n_evaluations < 1 or n_timesteps // n_evaluations < 1:
        raise ValueError(
            f"n_evaluations must be between 1 and the trial's {n_timesteps} "
            f"steps, got {n_evaluations}"
        )
    if sampler not in SAMPLERS:
        raise KeyError(f"unknown sampler '{sampler}'; known: {', '.join(SAMPLERS)}")
    if pruner not in PRUNERS:
        raise KeyError(f"unknown pruner '{pruner}'; known: {', '.join(PRUNERS)}")
    device = resolve_device(device)
    cls = ALGOS[algo]
    entry = load_entry(conf, env_id, cls)
    base = entry.model_kwargs()
    env_kwargs = resolve_paths({**entry.env_kwargs, **(env_overrides or {})})
    scene_config(env_id, **env_kwargs)  # every option checked before the study is made
    log_folder = Path(log_folder)
    log_folder.mkdir(parents=True, exist_ok=True)
    url = storage or f"sqlite:///{(log_folder / 'optuna.db').resolve()}"
    study = optuna.create_study(
        study_name=study_name or f"{algo}_{env_id.replace('/', '_')}",
        storage=study_storage(url, heartbeat),
        load_if_exists=True,
        direction="maximize",
        sampler=SAMPLERS[sampler](seed=seed),
        pruner=PRUNERS[pruner](),
    )

    def objective(trial: optuna.Trial) -> float:
        trial.set_user_attr("host", socket.gethostname())
        trial.set_user_attr("pid", os.getpid())
        hp = {**base, **sample_mappo(trial)}
        gamma = float(hp.get("gamma", entry.gamma))  # the trial's discount, its normaliser's too
        env = make_env(
            env_id, entry.n_envs, env_kwargs, seed + trial.number, entry.normalize, gamma,
            entry.backend, device,
        )  # fmt: skip
        evaluation = TrialEval(trial, env_id, env_kwargs, n_timesteps // n_evaluations)
        try:
            model = cls(entry.policy, env, seed=seed + trial.number, device=device, **hp)
            model.set_logger(Logger(None, []))  # no files; Optuna's storage keeps the results
            model.learn(n_timesteps, callback=evaluation)
            return evaluation.last
        finally:
            evaluation.close()
            env.close()

    callbacks = []
    if max_total_trials is not None:
        from optuna.study import MaxTrialsCallback
        from optuna.trial import TrialState

        finished = (TrialState.COMPLETE, TrialState.PRUNED)
        callbacks.append(MaxTrialsCallback(max_total_trials, states=finished))
    study.optimize(objective, n_trials=n_trials, n_jobs=n_jobs, callbacks=callbacks)
    return study


def study_storage(url: str, heartbeat: int = 60) -> optuna.storages.BaseStorage:
    """The RDB storage at ``url`` with heartbeats every ``heartbeat`` s (0: none) and a grace
    of twice that; a server the URL names that does not answer is an error naming it."""
    import sqlalchemy.exc

    kwargs: dict[str, Any] = {}
    if heartbeat > 0:
        kwargs = {"heartbeat_interval": heartbeat, "grace_period": 2 * heartbeat}
    try:
        with warnings.catch_warnings():  # heartbeats are "experimental" to Optuna since 2.9
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return optuna.storages.RDBStorage(url, **kwargs)
    except ModuleNotFoundError as exc:
        raise ValueError(
            f"--storage {url}: its database driver is not installed ({exc.name}); for "
            "PostgreSQL: pip install 'sb3-synagent[postgres]'"
        ) from None
    except sqlalchemy.exc.OperationalError as exc:
        raise ValueError(
            f"--storage {url}: the database does not answer "
            f"({str(exc.orig).strip().splitlines()[0] if exc.orig else exc})"
        ) from None
