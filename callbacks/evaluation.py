"""Periodic imitation evaluation during training: every clip tracked from frame 0.

Every ``eval_freq`` environment steps the current policy (deterministic, with the training
``VecNormalize``'s current observation statistics) tracks each evaluation clip from its first
frame in its own scene; the success rate, mean episode length and mean episode reward go to the
logger (``eval/...``) and a row of ``evaluations.csv`` in the run folder. At the start it scores
open-loop PD tracking of the same clips once (``eval/baseline_...``), the bar to beat.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from sb3_synagent.callbacks.checkpoint import find_vecnormalize
from sb3_synagent.envs import make_scene
from sb3_synagent.eval.actors import PolicyActor, ReferencePD
from sb3_synagent.eval.imitation import eval_kwargs, evaluate, summarize
from sb3_synagent.policies.frozen import ObsNormalizer

FIELDS = ("timesteps", "actor", "succ_rate", "ep_len", "reward", "e_h_cm", "e_o_cm")


def live_actor(model) -> PolicyActor:
    """The model's policy as it is now, with its training ``VecNormalize``'s current
    observation statistics (frozen copies)."""
    norm = find_vecnormalize(model.get_env())
    normalizer = None
    if norm is not None and norm.norm_obs:
        rms = norm.obs_rms["obs"] if isinstance(norm.obs_rms, dict) else norm.obs_rms
        normalizer = ObsNormalizer(rms.mean.copy(), rms.var.copy(), norm.clip_obs, norm.epsilon)
    return PolicyActor(model.policy, normalizer)


class ImitationEval(BaseCallback):
    """:param env_id: the scene (``SynAgent/...``) the policy acts in
    :param env_kwargs: its options (evaluated from frame 0 to each clip's end)
    :param eval_freq: environment steps between evaluations
    :param run_dir: where ``evaluations.csv`` goes (None: only the logger)
    :param clips: clips to evaluate (default: all of the scene's)"""

    def __init__(
        self,
        env_id: str,
        env_kwargs: dict[str, Any],
        eval_freq: int,
        run_dir: str | Path | None = None,
        clips: list[str] | None = None,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        if eval_freq < 1:
            raise ValueError(f"eval_freq must be at least 1 step, got {eval_freq}")
        self.env_id, self.env_kwargs = env_id, eval_kwargs(env_kwargs)
        self.eval_freq, self.clips = eval_freq, clips
        self.path = None if run_dir is None else Path(run_dir) / "evaluations.csv"
        self.history: list[dict] = []
        self.baseline: dict | None = None
        self._env = None
        self._last = 0

    def _init_callback(self) -> None:
        self._env = make_scene(self.env_id, **self.env_kwargs)
        self.baseline = summarize(evaluate(self._env, ReferencePD(), self.clips), "baseline")
        if self.path is not None and self.path.exists():
            self._last = self.model.num_timesteps  # resumed: keep the rows written before
        elif self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(",".join(FIELDS) + "\n")
            self._append({"timesteps": 0, "actor": "reference_pd", **self.baseline})

    def _append(self, row: dict) -> None:
        if self.path is None:
            return
        with self.path.open("a") as f:
            f.write(",".join(str(row[k]) for k in FIELDS) + "\n")

    def evaluate_now(self) -> dict:
        row = summarize(evaluate(self._env, live_actor(self.model), self.clips), "policy")
        row.update(timesteps=int(self.model.num_timesteps), actor="policy")
        self.history.append(row)
        for key in ("succ_rate", "ep_len", "reward"):
            self.logger.record(f"eval/{key}", row[key])
            self.logger.record(f"eval/baseline_{key}", self.baseline[key])
        self._append(row)
        return row

    def _on_step(self) -> bool:
        if self.model.num_timesteps - self._last >= self.eval_freq:
            self._last = self.model.num_timesteps
            self.evaluate_now()
        return True

    def _on_training_end(self) -> None:
        if not self.history or self.history[-1]["timesteps"] != self.model.num_timesteps:
            self.evaluate_now()
        self.close()

    def close(self) -> None:
        """Close the evaluation scene (also when training stopped early, e.g. pruned)."""
        if self._env is not None:
            self._env.close()
            self._env = None


class TrialEval(ImitationEval):
    """An Optuna trial's evaluations (rl-zoo's ``TrialEvalCallback``, for imitation): every
    ``eval_freq`` steps the mean episode return from frame 0 over the clips is reported to
    ``trial`` at the current step; ``optuna.TrialPruned`` is raised when its pruner says so.
    ``last`` is the latest evaluation's return (the trial's value)."""

    def __init__(
        self,
        trial,
        env_id: str,
        env_kwargs: dict[str, Any],
        eval_freq: int,
        clips: list[str] | None = None,
    ):
        super().__init__(env_id, env_kwargs, eval_freq, clips=clips)
        self.trial = trial
        self.last = float("nan")

    def evaluate_now(self) -> dict:
        import optuna

        row = super().evaluate_now()
        self.last = float(row["reward"])
        self.trial.report(self.last, row["timesteps"])
        if self.trial.should_prune():
            raise optuna.TrialPruned(
                f"pruned at {row['timesteps']} steps (evaluation return {self.last:.3f})"
            )
        return row
