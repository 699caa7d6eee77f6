"""How a stage's run starts: ``init`` callables that ``train`` applies to a new model.

- :func:`start_from_solo`: the duo run from the solo run's weights and observation statistics;
- :func:`continue_from`: a run from another of the same observations and actions (its
  weights and statistics: a filter round, a Stage II adaptation from the base model),
  optionally with the observation statistics re-fitted to the new scenes
  (:func:`refit_obs_statistics`);
- :func:`start_at_reference_pd`: the solo actor cloned from open-loop PD tracking of the
  reference (the warm start);
- :func:`noise_in_radians`: every joint's exploration noise in radians of PD target.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch as th

from sb3_synagent.algos.cloning import fit_actor, reference_samples
from sb3_synagent.callbacks.checkpoint import find_vecnormalize, load_stats
from sb3_synagent.common.io import atomic_write_json
from sb3_synagent.common.normstats import read_obs_stats, read_return_stats
from sb3_synagent.policies.renormalise import fold_normalisation
from sb3_synagent.policies.transfer import transfer_weights
from sb3_synagent.training.runs import RunInfo, read_weights


def same_actions(info: RunInfo, model) -> None:
    """Refuse to start ``model`` from the run ``info`` when their actions mean other PD
    targets (another action mode or scale): weights of the same shape would act otherwise."""
    own = model.get_env().env_method("action_convention")[0]
    theirs = info.action_convention()
    if theirs != own:
        raise ValueError(
            f"{info.root}: its policy acts by {theirs.mode} PD targets ({theirs}), this run's "
            f"scenes by {own.mode} ({own}); a policy cannot be continued in another action "
            "mode (distil it into one of this mode instead: Stage II's DAgger converts)"
        )


def start_from_solo(solo_dir: Path):
    """``init`` for the duo run: the solo policy's weights and observation statistics."""

    def init(model) -> None:
        info = RunInfo.read(solo_dir)
        same_actions(info, model)
        transfer_weights(read_weights(info.model_path()), model.policy)
        stats, norm = info.normalizer_path(), find_vecnormalize(model.get_env())
        if stats is None or norm is None:
            return
        mean, var, count = read_obs_stats(stats)  # the solo run's Box observation
        rms, d = norm.obs_rms["obs"], mean.shape[0]
        rms.mean[:d], rms.var[:d] = mean, var
        rms.mean[d:], rms.var[d:] = 0.0, 1.0  # the one-hot id
        rms.count = count
        norm.ret_rms.mean, norm.ret_rms.var, norm.ret_rms.count = read_return_stats(stats)

    return init


def continue_from(run_dir: Path, refit_steps: int = 0, record: Path | None = None):
    """``init`` copying a run of the same observations and actions: its weights and
    observation statistics; with ``refit_steps`` > 0 those statistics are then re-fitted to the
    new run's scenes (:func:`refit_obs_statistics`, its figures written to ``record``)."""

    def init(model) -> None:
        info = RunInfo.read(run_dir)
        same_actions(info, model)
        model.policy.load_state_dict(read_weights(info.model_path()))
        norm, stats = find_vecnormalize(model.get_env()), info.normalizer_path()
        if norm is not None and stats is not None:
            load_stats(norm, stats)
        if refit_steps > 0:
            figures = refit_obs_statistics(model, refit_steps)
            if record is not None:
                atomic_write_json(record, {"source": str(run_dir), **figures})

    return init


def refit_obs_statistics(model, steps: int) -> dict:
    """The observation statistics of ``model``'s ``VecNormalize`` replaced by those of the
    observations its policy meets acting (deterministically) for ``steps`` steps of its own
    environment, the change folded into the policy's first layers
    (:func:`~sb3_synagent.policies.renormalise.fold_normalisation`) so it acts as before.
    Dimensions that do not vary in those steps keep their statistics. Returns the figures:
    samples, and the mean square of the normalised observation (1 when the statistics fit)
    under the old statistics and the new."""
    norm = find_vecnormalize(model.get_env())
    if norm is None or not norm.norm_obs or not isinstance(norm.obs_rms, dict):
        raise ValueError(
            "re-fitting observation statistics needs a run with 'normalize: true' on a "
            "multi-agent scene (Dict observations)"
        )
    raw = norm.venv
    rows: dict[str, list[np.ndarray]] = {key: [] for key in norm.obs_rms}
    obs = raw.reset()
    for _ in range(steps):
        for key in rows:
            rows[key].append(np.array(obs[key], np.float64))
        action, _ = model.policy.predict(norm.normalize_obs(obs), deterministic=True)
        obs = raw.step(action)[0]
    figures: dict = {"steps": steps}
    for key, rms in norm.obs_rms.items():
        x = np.concatenate(rows[key])
        mean, var = x.mean(axis=0), x.var(axis=0)
        still = var < 1e-12
        mean[still], var[still] = rms.mean[still], rms.var[still]
        before = ((x - rms.mean) ** 2 / (rms.var + norm.epsilon)).mean(axis=0)
        fold_normalisation(model.policy, key, (rms.mean, rms.var), (mean, var), norm.epsilon)
        rms.mean, rms.var, rms.count = mean, var, float(len(x))
        after = ((x - mean) ** 2 / (var + norm.epsilon)).mean(axis=0)
        figures[key] = {
            "samples": len(x),
            "dims_refit": int((~still).sum()),
            "mean_square_before": {"median": float(np.median(before)), "max": float(before.max())},
            "mean_square_after": {"median": float(np.median(after)), "max": float(after.max())},
        }
    return figures


def noise_in_radians(radians: float):
    """``init``: each action dimension's ``log_std`` set so that its noise is ``radians`` of
    PD target (the environments' ``action_radians()``)."""

    def init(model) -> None:
        per_unit = np.asarray(model.get_env().env_method("action_radians")[0], np.float64)
        with th.no_grad():
            model.policy.log_std.copy_(th.as_tensor(np.log(radians / per_unit)))

    return init


def start_at_reference_pd(
    samples: int, epochs: int, run_dir: Path, seed: int = 0, noise: tuple[float, ...] = (0.0,)
):
    """``init`` for the solo run: its actor cloned from open-loop PD tracking of the reference
    (:mod:`~sb3_synagent.algos.cloning`) on the run's own environments, the ``samples`` split
    evenly over tracking with each of the ``noise`` levels (radians of PD target), their
    observation statistics started from those samples; ``warm_start.json`` records the
    losses."""
    if not noise:
        raise ValueError("start_at_reference_pd needs at least one noise level (0.0: none)")

    def init(model) -> None:
        norm = find_vecnormalize(model.get_env())
        raw = model.get_env() if norm is None else norm.venv
        parts = [
            reference_samples(raw, max(samples // len(noise), 1), level, seed + i)
            for i, level in enumerate(noise)
        ]
        obs = np.concatenate([p[0] for p in parts])
        actions = np.concatenate([p[1] for p in parts])
        if norm is not None and norm.norm_obs:
            norm.obs_rms.update(obs)
            obs = norm.normalize_obs(obs)
        losses = fit_actor(model.policy, obs, actions, epochs, seed=seed)
        atomic_write_json(
            run_dir / "warm_start.json",
            {
                "samples": len(obs),
                "epochs": epochs,
                "noise_radians": list(noise),
                "loss_first_epoch": losses[0],
                "loss_last_epoch": losses[-1],
            },
        )

    return init
