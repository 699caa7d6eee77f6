"""Stage III: the trajectory-conditioned student distilled from the imitation teachers.

``student/``: DAgger-PPO (:class:`~sb3_synagent.algos.dagger.DAggerPPO`) on
``SynAgent/PairTrajectory-v0``, the student a :class:`~sb3_synagent.policies.cvae.CVAEPolicy`
that sees the trajectory observation (agent and object state, interaction graph, and the next
T object positions as its ``"condition"``), never an agent reference; each slot's teacher (the
Stage I and II runs given, routed by clip) reads the imitation observation of the same state
(the env's ``"teacher"`` group); the imitation reward for rounds l < L, then the
object-trajectory reward (:class:`~sb3_synagent.callbacks.reward_switch.RewardSwitch`).
The ablations are runs beside it with the same step budget, each from its own resolved entry
(``configs/<run>.yml``, written here, saved with the run): ``no_switch`` (the imitation reward
throughout), ``no_dagger`` (MAPPO on the trajectory reward from scratch, no teachers),
``mlp_student`` (a plain MLP actor on obs + condition instead of the cVAE), ``learned_prior``
(the cVAE with a learned prior). The CooHOI-style baseline (``baselines: [coohoi]``) is two
runs with the same budget in all: one agent, then two from its weights, told only the final
target (:mod:`~sb3_synagent.pipeline.coohoi`).

Then ``control.{csv,json,md}`` (and ``control.png``, the same as bars): with teachers off and
z at its posterior mean, every clip along its own object path and along each commanded path of
the settings (new trajectories), for every run, the zero-action policy and the untrained
student (:mod:`~sb3_synagent.eval.control`); the baseline on the same clips and paths in its
own scene (the goal task's observation). Resumable and fingerprinted like the other stages.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from gymnasium import spaces

from sb3_synagent.common.io import atomic_write_json, atomic_write_text, prefixed
from sb3_synagent.common.provenance import provenance
from sb3_synagent.common.schema import (
    NonNegativeInt,
    PositiveFloat,
    Probability,
    added_parameters,
    build_dataclass,
)
from sb3_synagent.envs import make_scene
from sb3_synagent.envs.registry import scene_config
from sb3_synagent.eval.actors import ZeroAction
from sb3_synagent.eval.imitation import eval_kwargs
from sb3_synagent.pipeline import coohoi
from sb3_synagent.pipeline.beside import beside
from sb3_synagent.pipeline.plan import StagePlan, run_plan
from sb3_synagent.pipeline.runs import (
    dataset_fingerprint,
    scene_teacher_bank,
    teacher_records,
    train_or_resume,
)
from sb3_synagent.policies import CVAEPolicy
from sb3_synagent.training.runs import RunInfo
from sb3_synagent.training.teachers import teacher_runs
from sb3_synagent.training.zoo import read_zoo_file
from sb3_synagent.wrappers.selfplay import slot_space

TRAJ = "SynAgent/PairTrajectory-v0"
Ablation = Literal["no_switch", "no_dagger", "mlp_student", "learned_prior"]
ABLATIONS: tuple[Ablation, ...] = ("no_switch", "no_dagger", "mlp_student", "learned_prior")
Baseline = Literal["coohoi"]
LABELS = {
    "student": "SynAgent (cVAE, DAgger, reward switch)",
    "no_switch": "without the reward switch",
    "no_dagger": "without DAgger (PPO from scratch)",
    "mlp_student": "MLP student instead of the cVAE",
    "learned_prior": "cVAE with a learned prior",
    "zero": "zero action",
    "untrained": "untrained student",
    "coohoi": coohoi.LABEL,
}
DEFAULT_PATHS = {
    "line_forward_1m": "line:1,0",
    "line_back_1m": "line:-1,0",
    "line_left_1m": "line:0,1",
    "line_right_1m": "line:0,-1",
    "arc_left_60": "arc:1,60",
    "arc_right_60": "arc:1,-60",
}


def dagger_keys() -> tuple[str, ...]:
    """DAgger-PPO's own hyperparameters (what MAPPO does not take; its teachers are objects,
    not file values)."""
    from sb3_synagent.algos import DAggerPPO

    return tuple(n for n in added_parameters(DAggerPPO) if n != "teachers")


@dataclass(frozen=True)
class Stage3Settings:
    """The ``stage3:`` section of a Stage III file.

    :param switch_round: L: rounds l < L pay the imitation reward, later ones the trajectory
        reward
    :param ablations: the ablation runs beside the student (same step budget)
    :param paths: the commanded paths of the control table (name -> shape or way-point file,
        :mod:`~sb3_synagent.motion.paths`), each run after every training clip's own path
    :param speed: m/s along a commanded path; ``hold``: seconds its end is held
    :param threshold: metres of the Markdown table's success, any positive number (the CSV
        has it beside 0.2, 0.3 and 0.5)
    :param baselines: the baselines trained beside the student (``coohoi``: the CooHOI-style
        one, :mod:`~sb3_synagent.pipeline.coohoi`), the same step budget each
    :param coohoi_solo_share: the part of the baseline's budget spent on its one-agent run
        (0: two agents from scratch; below 1)
    :param baselines_beside: train the baselines in a second process while the runs train,
        each on one physics thread (:mod:`~sb3_synagent.pipeline.beside`: on 2 cores the
        pair takes about 40 % less wall time than one after the other); False: after them
    """

    switch_round: NonNegativeInt = 20
    ablations: tuple[Ablation, ...] = ABLATIONS
    baselines: tuple[Baseline, ...] = ("coohoi",)
    coohoi_solo_share: Probability = 0.25
    baselines_beside: bool = False
    paths: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_PATHS))
    speed: PositiveFloat = 0.5
    hold: float = 1.0
    threshold: PositiveFloat = 0.3

    def __post_init__(self):
        from sb3_synagent.motion.paths import check_path, pace_error

        for name in ("speed", "hold"):
            why = pace_error(name, getattr(self, name))
            if why:  # "speed = x: must be ..." -> "field 'speed' = x: must be ..."
                raise ValueError(f"field '{name}'{why[len(name) :]}")
        if not np.isfinite(self.threshold):
            raise ValueError(f"field 'threshold' = {self.threshold}: must be a finite number (m)")

        if self.coohoi_solo_share >= 1:
            raise ValueError(
                f"field 'coohoi_solo_share' = {self.coohoi_solo_share}: must be below 1 (the "
                "two-agent run needs steps of its own)"
            )
        for name, spec in self.paths.items():  # every path read now, not after the training
            try:
                check_path(spec)
            except ValueError as exc:
                raise ValueError(f"field 'paths.{name}' = {spec!r}: {exc}") from None

    @classmethod
    def from_file(cls, path: str | Path) -> Stage3Settings:
        data = read_zoo_file(path)
        if TRAJ not in data:
            raise KeyError(f"{path}: no entry '{TRAJ}': the student is trained on it")
        return build_dataclass(cls, data.get("stage3") or {}, str(path), "stage3.")


def variant_entries(raw: dict[str, Any]) -> dict[str, tuple[str, dict[str, Any]]]:
    """Each run's algorithm and resolved entry from the file's entry ``raw`` (the student's)."""
    env = dict(raw.get("env_kwargs") or {})
    pk = dict(raw.get("policy_kwargs") or {})
    student = {**raw, "env_kwargs": {**env, "reward_task": "imitation"}}
    no_dagger = {k: v for k, v in raw.items() if k not in dagger_keys()}
    no_dagger["env_kwargs"] = {**env, "reward_task": "trajectory"}
    cvae = added_parameters(CVAEPolicy)
    mlp_kwargs = {k: v for k, v in pk.items() if k not in cvae}
    return {
        "student": ("dagger", student),
        "no_switch": ("dagger", student),
        "no_dagger": ("mappo", no_dagger),
        "mlp_student": (
            "dagger",
            {
                **student,
                "policy": "CentralValuePolicy",
                "policy_kwargs": {**mlp_kwargs, "actor_keys": ["obs", "condition"]},
            },
        ),
        "learned_prior": ("dagger", {**student, "policy_kwargs": {**pk, "prior": "learned"}}),
    }


def trained_clips(runs: Sequence[Any], chosen: Sequence[str] | None, where: str) -> list[str]:
    """The clips the student trains on: every teacher's (``chosen`` None) or ``chosen`` (the
    entry's ``env_kwargs.clips``), each of which must have a teacher."""
    taught = sorted({c for t in runs for c in t.clips})
    if chosen is None:
        return taught
    unknown = sorted(set(chosen) - set(taught))
    if unknown:
        raise ValueError(
            f"{where}: {TRAJ}.env_kwargs.clips: {unknown[0]!r} has no teacher; the teachers' "
            f"clips: {', '.join(taught)}"
        )
    return sorted(chosen)


def _check_groups(config, source: str) -> None:
    """The student's scene must hand out the condition and the teachers' group."""
    if not config.condition_terms:
        raise ValueError(
            f"{source}: env_kwargs.condition_terms is not set; Stage III's student reads the "
            "trajectory as its condition: condition_terms: [trajectory]"
        )
    if config.teacher_obs_terms is None:
        raise ValueError(
            f"{source}: env_kwargs.teacher_obs_terms is not set; the teachers read the "
            "imitation observation they were trained on: teacher_obs_terms: imitation"
        )
    if config.action_mode != "absolute":
        raise ValueError(
            f"{source}: env_kwargs.action_mode is {config.action_mode!r}; a residual action "
            "adds to the reference motion the student must not see: use absolute"
        )


def teacher_slot_space(slot: spaces.Dict, n_agents: int) -> spaces.Dict:
    """The slots as the teachers were trained on them: ``"obs"`` = the teacher group, a
    ``"state"`` of their width (their critics are never run)."""
    own = slot["teacher"].shape[0] - n_agents  # type: ignore[index]
    return spaces.Dict(
        {
            "obs": slot["teacher"],
            "state": spaces.Box(-np.inf, np.inf, (n_agents * own,), np.float32),
        }
    )


@dataclass(kw_only=True)
class Stage3Plan(StagePlan):
    """Stage III resolved: the settings (paths, pace and threshold read), the teachers and
    their bank, the student's scene options and every run's algorithm and entry."""

    conf: Path
    dataset: Path
    settings: Stage3Settings
    runs: list[Any]
    bank: Any
    env_kwargs: dict[str, Any]
    clips: list[str]
    steps: int | None
    variants: dict[str, tuple[str, dict[str, Any]]]
    names: list[str]
    baseline_runs: dict[str, Any]


def plan_stage3(
    teachers: list[str | Path],
    dataset: str | Path,
    conf: str | Path,
    out: str | Path,
    seed: int = 0,
    steps: int | None = None,
    device: str = "auto",
) -> Stage3Plan:
    """Every input of the student, its ablations, the baseline and the control table read and
    checked (nothing written)."""
    from sb3_synagent.training.devices import resolve_device

    device = resolve_device(device)
    from sb3_synagent.algos import DAggerPPO
    from sb3_synagent.training.run import ALGOS
    from sb3_synagent.training.zoo import check_entry

    conf, out = Path(conf), Path(out)
    dataset = Path(dataset).expanduser().resolve()
    settings = Stage3Settings.from_file(conf)
    raw = read_zoo_file(conf)[TRAJ] or {}
    entry = check_entry(raw, TRAJ, DAggerPPO, str(conf))
    runs = teacher_runs(teachers, dataset)
    clips = trained_clips(runs, entry.env_kwargs.get("clips"), str(conf))
    env_kwargs = {**entry.env_kwargs, "dataset": str(dataset), "clips": clips}
    config = scene_config(TRAJ, **env_kwargs)
    _check_groups(config, str(conf))
    variants = variant_entries(raw)
    names = ["student", *settings.ablations]
    for name in names:  # every run's entry checked now, not when its turn comes
        algo, variant = variants[name]
        check_entry(variant, TRAJ, ALGOS[algo], f"{conf} ({name} run)")
    record: dict[str, Any] = {
        "dataset": str(dataset),
        "dataset_content": dataset_fingerprint(dataset),
        "entry": raw,
        "stage3": asdict(settings),
        "seed": seed,
        "steps": steps,
        "teachers": teacher_records(runs),
    }
    budget = steps or raw.get("n_timesteps")
    if settings.baselines and not budget:
        raise ValueError(
            f"{conf}: {TRAJ} has no n_timesteps (nor --steps): the baselines train with the "
            "student's budget"
        )
    baseline_runs = coohoi.coohoi_entries(
        raw, dagger_keys(), int(budget or 0), settings.coohoi_solo_share
    )
    for name, (algo, env_id, variant) in baseline_runs.items():
        check_entry(variant, env_id, ALGOS[algo], f"{conf} ({name} run)")
    bank = scene_teacher_bank(
        runs, TRAJ, env_kwargs, device, lambda scene, n: teacher_slot_space(slot_space(scene), n)
    )
    owned = [*names, *baseline_runs, "configs", "stage3.json"]
    owned += ["control.csv", "control.json", "control.md", "control.png"]
    return Stage3Plan(
        kind="stage3",
        out=out,
        record=record,
        owned=owned,
        seed=seed,
        device=device,
        resolved={
            "teachers": {t.name: len(t.clips) for t in runs},
            "student clips": clips,
            "runs": {n: variants[n][0] for n in names},
            "baselines": list(baseline_runs),
            "control paths": dict(settings.paths),
        },
        conf=conf,
        dataset=dataset,
        settings=settings,
        runs=runs,
        bank=bank,
        env_kwargs=env_kwargs,
        clips=clips,
        steps=steps,
        variants=variants,
        names=names,
        baseline_runs=baseline_runs,
    )


def run_stage3(
    teachers: list[str | Path],
    dataset: str | Path,
    conf: str | Path,
    out: str | Path,
    seed: int = 0,
    progress: bool = True,
    steps: int | None = None,
    overwrite: bool = False,
    device: str = "auto",
) -> Path:
    """Train the student and its ablations from the ``teachers`` (Stage I folders or run
    folders, Stage II runs included) on ``dataset`` (holding every teacher's clips), then the
    control table; returns ``out`` (``stage3.json``, ``control.{csv,json,md}``). Everything
    is checked first (:func:`plan_stage3`)."""
    plan = plan_stage3(teachers, dataset, conf, out, seed, steps, device)
    return run_plan(plan, execute_stage3, overwrite, progress)


def execute_stage3(plan: Stage3Plan, progress: bool = True) -> Path:
    """The runs, the baseline (beside them, with ``baselines_beside``) and the control table,
    as planned, into the claimed folder."""
    out, seed, settings = plan.out, plan.seed, plan.settings
    overrides = {"dataset": str(plan.dataset), "clips": plan.clips}
    goal_runs = {}
    baseline = (out, plan.baseline_runs, overrides, seed)
    wanted = "coohoi" in settings.baselines
    if wanted and settings.baselines_beside and not (out / "coohoi" / "final.zip").exists():
        args = (*baseline, False, plan.device)
        with beside("the CooHOI-style baseline", coohoi.train_coohoi, *args):
            trained = _train_runs(plan, overrides, progress)
    else:
        trained = _train_runs(plan, overrides, progress)
    if wanted:  # trained here, or (beside) finished: read back
        goal_runs["coohoi"] = coohoi.train_coohoi(*baseline, progress, plan.device)
    rows = control_tables(trained, plan.env_kwargs, settings, out / "control", seed, goal_runs)
    summary = {
        **plan.record,
        "runs": {k: str(v) for k, v in {**trained, **goal_runs}.items()},
        "control": rows,
        **provenance(seed=seed),
    }
    atomic_write_json(out / "stage3.json", summary)
    return out


def _train_runs(plan: Stage3Plan, overrides: dict[str, Any], progress: bool) -> dict[str, Path]:
    """The student and its ablations, each trained, resumed or kept."""
    from sb3_synagent.callbacks.dagger import DAggerSchedule
    from sb3_synagent.callbacks.reward_switch import RewardSwitch

    out, seed, settings = plan.out, plan.seed, plan.settings
    trained: dict[str, Path] = {}
    for name in plan.names:
        algo, variant = plan.variants[name]
        path = out / "configs" / f"{name}.yml"
        atomic_write_text(path, yaml.safe_dump({TRAJ: variant}, sort_keys=False))
        callbacks: list[Any] = []
        model_kwargs: dict[str, Any] = {}
        if algo == "dagger":
            callbacks.append(DAggerSchedule())
            model_kwargs["teachers"] = plan.bank
        if name != "no_switch" and algo == "dagger":
            callbacks.append(RewardSwitch(settings.switch_round))
        trained[name] = train_or_resume(
            out / name,
            algo=algo,
            env_id=TRAJ,
            conf=path,
            seed=seed,
            env_overrides=overrides,
            progress=progress,
            n_timesteps=plan.steps,
            model_kwargs=model_kwargs,
            callbacks=callbacks,
            device=plan.device,
        )
    return trained


def control_tables(
    runs: dict[str, Path],
    env_kwargs: dict[str, Any],
    settings: Stage3Settings,
    out: Path,
    seed: int = 0,
    goal_runs: dict[str, Path] | None = None,
) -> dict[str, list[dict]]:
    """Every run, the zero-action policy and the untrained student along the clips' own and
    the commanded paths, and the ``goal_runs`` (the goal task's baselines) in a goal scene of
    the same clips; written as ``out.{csv,json,md}``."""
    from sb3_synagent.eval.control import (
        control_table,
        control_thresholds,
        evaluate_control,
        write_control,
    )
    from sb3_synagent.pipeline.plots import plot_control
    from sb3_synagent.training.runs import actor_from_run

    env = make_scene(TRAJ, **eval_kwargs(env_kwargs))
    actors: dict[str, Any] = {
        LABELS.get(k, k): actor_from_run(run, env, LABELS.get(k, k)) for k, run in runs.items()
    }
    actors[LABELS["zero"]] = ZeroAction(LABELS["zero"])
    if "student" in runs:
        actors[LABELS["untrained"]] = untrained_actor(runs["student"], env, seed)
    episodes = {
        m: evaluate_control(env, a, None, settings.paths, settings.speed, settings.hold)
        for m, a in actors.items()
    }
    env.close()
    for key, run in (goal_runs or {}).items():
        info = RunInfo.read(run)
        goal_env = make_scene(info.env_id, **eval_kwargs(info.env_kwargs))
        label = LABELS.get(key, key)
        episodes[label] = evaluate_control(
            goal_env,
            actor_from_run(run, goal_env, label),
            env.clip_names,
            settings.paths,
            settings.speed,
            settings.hold,
        )
        goal_env.close()
    thresholds = control_thresholds(settings.threshold)
    tables = {m: control_table(e, thresholds) for m, e in episodes.items()}
    write_control(tables, episodes, out, settings.threshold)
    plot_control(episodes, prefixed(out, ".png"), settings.threshold)
    return tables


def untrained_actor(run: Path, env, seed: int):
    """The run's policy as built before training (its seed's initial weights)."""
    import torch as th

    from sb3_synagent.eval.actors import PolicyActor
    from sb3_synagent.training.run import ALGOS
    from sb3_synagent.training.zoo import policy_kwargs
    from sb3_synagent.wrappers.selfplay import slot_space as space_of

    info = RunInfo.read(run)
    algo: Any = ALGOS[info.algo]
    cls = algo.policy_aliases[info.entry.get("policy", "MlpPolicy")]
    kwargs = policy_kwargs(cls, info.entry.get("policy_kwargs"), str(run), "policy_kwargs")
    th.manual_seed(seed)
    agent = env.possible_agents[0]
    policy = cls(space_of(env), env.action_space(agent), lambda _: 0.0, **kwargs)
    return PolicyActor(policy, None, LABELS["untrained"])
