"""Stage II, part 2: the base model adapted to two-person scenes, with its init ablation.

Per two-person subset (or all pair clips together), MAPPO on ``SynAgent/PairImitation-v0``
(agent-agent collisions on) from each of the ``inits``, the same steps each:

- ``base``: the distilled base model's weights and observation statistics (the paper's pi^m);
- ``scratch``: random weights;
- ``teacher``: one Stage I teacher's (the first given), the paper's "without the single-agent
  initialisation" row read the other way round: one solo-trained policy instead of the base.

With ``centralised``, one more run from scratch: plain PPO on ``SynAgent/PairImitationCentral-v0``,
one policy reading both agents' observations and acting both (the paper's centralised
baseline), to compare with the shared-weight decentralised ``scratch`` run of the same steps.

Then the imitation table on every pair clip from frame 0 for those runs, the zero-shot base
model, the InterMimic-style baseline (each agent acted on its own by a Stage I solo policy,
never trained jointly) and open-loop PD tracking, and each run's last three evaluations.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Literal

from sb3_synagent.envs import make_scene
from sb3_synagent.envs.registry import SCENES
from sb3_synagent.eval.actors import ReferencePD
from sb3_synagent.eval.imitation import EpisodeResult, eval_kwargs, evaluate, imitation_table
from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.pipeline.runs import subset_groups, train_or_resume
from sb3_synagent.pipeline.starts import continue_from, start_from_solo
from sb3_synagent.training.runs import RunInfo, actor_from_run
from sb3_synagent.training.teachers import TeacherRun

PAIR = "SynAgent/PairImitation-v0"
CENTRAL = "SynAgent/PairImitationCentral-v0"
Init = Literal["base", "scratch", "teacher"]
INITS: tuple[Init, ...] = ("base", "scratch", "teacher")
LABELS = {
    "base": "SynAgent (from the base model)",
    "scratch": "from scratch",
    "teacher": "from one Stage I teacher",
    "centralised": "centralised, from scratch",
    "zero-shot": "base model, zero-shot",
    "intermimic": "InterMimic-style",
    "pd": "reference PD",
}


def pair_groups(dataset: str | Path, per_subset: bool) -> dict[str, list[str]]:
    """Group name -> the two-person clips adapted to together."""
    entries = [e for e in Dataset.load(dataset).clips if e.n_agents == 2]
    if not entries:
        raise ValueError(f"{dataset}: no two-person clips to adapt the base model to")
    return subset_groups(entries, per_subset)


def _init(kind: str, base: Path, teacher: TeacherRun, refit_steps: int, run_dir: Path):
    record = run_dir / "refit.json"
    if kind == "base":
        return continue_from(base, refit_steps, record)
    if kind == "teacher":
        one_agent = SCENES[RunInfo.read(teacher.run).env_id]["n_agents"] == 1
        if one_agent:
            return start_from_solo(teacher.run)
        return continue_from(teacher.run, refit_steps, record)
    return None


def adapt_group(
    out: Path,
    names: list[str],
    inits: tuple[str, ...],
    base: Path,
    teacher: TeacherRun,
    conf: Path,
    pairs: Path,
    seed: int,
    eval_freq: int,
    progress: bool,
    steps: int | None,
    centralised: bool = False,
    refit_steps: int = 0,
    device: str = "cpu",
) -> dict[str, Path]:
    """The group's adaptation runs, one per init (trained, resumed or kept), and the
    centralised one; ``refit_steps`` > 0 re-fits a started run's observation statistics to
    the pair scenes (:func:`~sb3_synagent.pipeline.starts.refit_obs_statistics`)."""
    common: dict[str, Any] = dict(
        conf=conf,
        seed=seed,
        device=device,
        env_overrides={"dataset": str(pairs), "clips": names},
        eval_freq=eval_freq,
        progress=progress,
        n_timesteps=steps,
    )
    runs = {
        kind: train_or_resume(
            out / kind,
            algo="mappo",
            env_id=PAIR,
            init=_init(kind, base, teacher, refit_steps, out / kind),
            **common,
        )
        for kind in inits
    }
    if centralised:
        runs["centralised"] = train_or_resume(
            out / "centralised", algo="ppo", env_id=CENTRAL, **common
        )
    return runs


def evaluate_group(
    runs: dict[str, Path], base: Path, solo: Path, names: list[str]
) -> dict[str, list[EpisodeResult]]:
    """Every method's episodes on the group's clips from frame 0."""
    first = next(iter(runs.values()))
    env = make_scene(PAIR, **{**eval_kwargs(RunInfo.read(first).env_kwargs), "clips": names})
    actors: dict[str, Any] = {LABELS[k]: actor_from_run(run, env) for k, run in runs.items()}
    actors[LABELS["zero-shot"]] = actor_from_run(base, env)
    actors[LABELS["intermimic"]] = actor_from_run(solo, env)
    actors[LABELS["pd"]] = ReferencePD()
    episodes = {m: evaluate(env, a, names) for m, a in actors.items()}
    env.close()
    return episodes


def last_evaluations(path: str | Path, n: int = 3) -> list[dict[str, float]]:
    """The policy rows of a run's last ``n`` evaluations (``evaluations.csv``)."""
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["actor"] == "policy"]
    keep = ("timesteps", "succ_rate", "ep_len", "reward")
    return [{k: float(r[k]) for k in keep} for r in rows[-n:]]


def tables(episodes: dict[str, list[EpisodeResult]]) -> dict[str, list[dict]]:
    return {m: imitation_table(e) for m, e in episodes.items()}
