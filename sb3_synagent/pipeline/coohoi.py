"""The CooHOI-style baseline of Stage III's control table, trained with the student's budget.

CooHOI (SYNAGENT.md, "Stages II and III") trains one agent to carry a box to a target, then
two agents with shared weights fine-tuned from it, with no central critic; it is told only the
final target and sees the object as box corners, a held point and a standing point
(:mod:`~sb3_synagent.envs.terms.goal`, the ``"goal"`` task). Here, from the Stage III file's
student entry (its scene options, PPO numbers and network widths, none of the cVAE's or
DAgger's):

1. ``coohoi_solo/``: PPO on ``SynAgent/SoloGoal-v0``, one agent starting as each clip's first
   person (``clip_agents: [0]``), twice the student's scenes (the same samples per rollout),
   ``solo_share`` of the budget;
2. ``coohoi/``: MAPPO on ``SynAgent/PairGoal-v0`` (collisions on, the critic on the agent's
   own observation) from the solo run's weights and statistics, the rest of the budget.

No AMP style reward (no motion prior is built here): CooHOI pays half its reward for style.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from sb3_synagent.common.io import atomic_write_text
from sb3_synagent.common.schema import added_parameters
from sb3_synagent.pipeline.runs import train_or_resume
from sb3_synagent.pipeline.starts import start_from_solo
from sb3_synagent.policies import CentralValuePolicy, CVAEPolicy

SOLO_GOAL, PAIR_GOAL = "SynAgent/SoloGoal-v0", "SynAgent/PairGoal-v0"
LABEL = "CooHOI-style (final target only, no AMP)"
#: the student's scene options the goal task has no use for
_STUDENT_ONLY_ENV = (
    "teacher_obs_terms",
    "condition_terms",
    "reward_task",
    "trajectory_horizon",
    "trajectory_stride",
    "obs_terms",
    "task",
    "command_paths",  # drawn paths are the trajectory task's: the goal task is told its end
)


def coohoi_entries(
    raw: dict[str, Any], not_ppo: tuple[str, ...], budget: int, solo_share: float
) -> dict[str, tuple[str, str, dict[str, Any]]]:
    """Run name -> (algorithm, environment id, resolved entry) of the two runs, from the
    student's entry ``raw``; ``not_ppo``: its keys PPO does not take (DAgger's)."""
    env = {k: v for k, v in (raw.get("env_kwargs") or {}).items() if k not in _STUDENT_ONLY_ENV}
    # the options of the cVAE and of the self-play policy, which the solo MlpPolicy lacks
    not_mlp = added_parameters(CVAEPolicy) + added_parameters(CentralValuePolicy)
    pk = {k: v for k, v in (raw.get("policy_kwargs") or {}).items() if k not in not_mlp}
    ppo = {
        k: v
        for k, v in raw.items()
        if k not in (*not_ppo, "policy", "policy_kwargs", "env_kwargs", "n_envs", "n_timesteps")
    }
    n_envs = int(raw.get("n_envs", 1))
    solo_steps = round(solo_share * budget)
    solo = {
        **ppo,
        "n_envs": 2 * n_envs,
        "n_timesteps": solo_steps,
        "policy": "MlpPolicy",
        "policy_kwargs": pk,
        "env_kwargs": {**env, "clip_agents": [0]},
    }
    pair = {
        **ppo,
        "n_envs": n_envs,
        "n_timesteps": budget - solo_steps,
        "policy": "CentralValuePolicy",
        "policy_kwargs": {**pk, "critic_obs": "local"},
        "env_kwargs": env,
    }
    runs: dict[str, tuple[str, str, dict[str, Any]]] = {}
    if solo_steps > 0:
        runs["coohoi_solo"] = ("ppo", SOLO_GOAL, solo)
    runs["coohoi"] = ("mappo", PAIR_GOAL, pair)
    return runs


def train_coohoi(
    out: Path,
    entries: dict[str, tuple[str, str, dict[str, Any]]],
    overrides: dict[str, Any],
    seed: int,
    progress: bool,
    device: str = "cpu",
) -> Path:
    """Train (or resume, or keep) the runs of :func:`coohoi_entries` under ``out``, each from
    its resolved entry written to ``out/configs/<run>.yml``; returns the two-agent run."""
    trained: dict[str, Path] = {}
    for name, (algo, env_id, entry) in entries.items():
        conf = out / "configs" / f"{name}.yml"
        atomic_write_text(conf, yaml.safe_dump({env_id: entry}, sort_keys=False))
        solo = trained.get("coohoi_solo")
        trained[name] = train_or_resume(
            out / name,
            algo=algo,
            env_id=env_id,
            conf=conf,
            seed=seed,
            env_overrides=overrides,
            progress=progress,
            init=start_from_solo(solo) if name == "coohoi" and solo is not None else None,
            device=device,
        )
    return trained["coohoi"]
