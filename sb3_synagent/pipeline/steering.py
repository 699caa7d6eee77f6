"""The steering student from nothing: data, teacher, student and the held-out evaluation.

One file (``zoo_configs/stage3_steering.yml``: a ``steering:`` section, a pair entry for the
teacher, the Stage III entry and ``stage3:`` section for the student) and one folder:

1. ``people/`` pair carries along routes (:class:`~sb3_synagent.motion.paths.Route`: turns,
   radius, stop and hold) from the synthetic generator; ``agent/`` retargeted without
   fingers; ``clips/`` excerpts from the lift on;
2. ``teacher/`` the base model adapted to those carries by MAPPO on
   ``SynAgent/PairImitation-v0`` (its weights and observation statistics as the start); then
   ``filter.{json,md}``: every clip tracked from frame 0, the clips held at least as long as
   the mean kept (train-to-filter's rule, :mod:`~sb3_synagent.callbacks.filtering`);
3. ``stage3/`` the student distilled from that teacher on the kept clips (or on every clip:
   ``student_clips: all``) (:mod:`~sb3_synagent.pipeline.stage3`, with its baselines), from
   ``configs/stage3.yml``;
4. ``heldout/`` starts of another seed (never trained or tuned on) and the held-out control
   table (:data:`~sb3_synagent.eval.steering.HELDOUT_PATHS`): the student, the untrained
   student, the zero action, the baselines and the shipped models of ``compare``.

Every phase is skipped when its result is there, so the same command continues a killed run
(a training resumes from its checkpoint).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from sb3_synagent.common.io import atomic_write_json, atomic_write_text, prefixed
from sb3_synagent.common.provenance import provenance
from sb3_synagent.common.schema import (
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    build_dataclass,
)
from sb3_synagent.pipeline.plan import StagePlan, run_plan
from sb3_synagent.retarget.pipeline import RetargetConfig
from sb3_synagent.training.zoo import read_zoo_file

PAIR = "SynAgent/PairImitation-v0"
TRAJ = "SynAgent/PairTrajectory-v0"
OWNED = ["people", "agent", "clips", "teacher", "filter.json", "filter.md", "configs"]
OWNED += ["teachers", "stage3", "heldout", "steering.json"]
TeacherGroups = Literal["one", "per_pair"]
StudentClips = Literal["kept", "all"]


@dataclass(frozen=True)
class SteeringSettings:
    """The ``steering:`` section: the training data (synthetic ``seed``, subject ``pairs``,
    ``pair_objects``, ``routes`` ``IN,TURN,RADIUS,OUT[,HOLD[,ACCEL]]`` at each of ``speeds``,
    excerpts of ``excerpt_seconds`` from ``excerpt_lead`` s before the lift (with
    ``excerpt_before_set_down``: ending sooner where the box starts back to the floor after the
    route's hold, :func:`~sb3_synagent.motion.excerpt.set_down_onset`), the retargeting's
    ``grip_depth``: closed hands laid on the box, None: as solved; ``sole_floor``: the soles
    kept on the floor; ``scale_heights``: the mesh on the people's heights scaled to the
    agent's legs: :class:`~sb3_synagent.retarget.pipeline.RetargetConfig`), the
    ``teachers`` (``one`` for every clip, or ``per_pair``: one per pair of people on its
    pair's clips, each for its entry's ``n_timesteps``) and their
    start ``base`` (a run folder or ``pretrained:<name>``), the ``student_clips`` (``kept``:
    those the filter kept; ``all``: every clip, the filter then only reported), the held-out starts
    (``heldout_*``: their seed, pairs, route and excerpt) and how the held-out paths are
    walked (speed, accel, hold), and the shipped or trained models ``compare``-d on them."""

    seed: NonNegativeInt = 11
    pairs: PositiveInt = 3
    pair_objects: tuple[str, ...] = ("box_long", "box_large")
    routes: tuple[str, ...] = ("1.5,0,1,0,1", "1,45,1,1,1", "1,-45,1,1,1")
    speeds: tuple[PositiveFloat, ...] = (0.6,)
    excerpt_seconds: PositiveFloat = 8.0
    excerpt_lead: float = -1.8
    excerpt_before_set_down: bool = False
    grip_depth: NonNegativeFloat | None = None
    sole_floor: bool = False
    scale_heights: bool = False
    base: str = "pretrained:stage1-tiny"
    teachers: TeacherGroups = "one"
    student_clips: StudentClips = "kept"
    heldout_seed: NonNegativeInt = 9001
    heldout_pairs: PositiveInt = 6
    heldout_route: str = "3,0,1,0,1"
    heldout_seconds: PositiveFloat = 2.5
    heldout_lead: float = -1.8
    heldout_speed: PositiveFloat = 0.6
    heldout_accel: NonNegativeFloat = 0.27
    heldout_hold: NonNegativeFloat = 1.0
    compare: tuple[str, ...] = ()

    def __post_init__(self):
        from sb3_synagent.motion.paths import Route, pace_error

        for name in ("routes", "heldout_route"):
            value = getattr(self, name)
            for spec in [value] if isinstance(value, str) else value:
                try:
                    Route.parse(spec)
                except ValueError as exc:
                    raise ValueError(f"field '{name}' = {spec!r}: {exc}") from None
        if self.heldout_seed == self.seed:
            raise ValueError(
                f"field 'heldout_seed' = {self.heldout_seed}: the held-out starts need a seed "
                "other than the training data's ('seed')"
            )
        for name, key in (("heldout_speed", "speed"), ("heldout_accel", "accel")):
            why = pace_error(key, getattr(self, name))
            if why:
                raise ValueError(f"field '{name}'{why[len(key) :]}")

    def retarget_config(self) -> RetargetConfig:
        """How the training data (and the held-out starts, made as it is) are retargeted:
        pairs without fingers, with this section's ``grip_depth``, ``sole_floor`` and
        ``scale_heights``."""
        return RetargetConfig(
            hands="none",
            grip_depth=self.grip_depth,
            sole_floor=self.sole_floor,
            scale_heights=self.scale_heights,
        )


@dataclass(kw_only=True)
class SteeringPlan(StagePlan):
    conf: Path
    settings: SteeringSettings
    teacher_entry: dict[str, Any]
    raw: dict[str, Any]


def plan_steering(conf: str | Path, out: str | Path, seed: int = 0, device: str = "auto"):
    """Every setting of the four phases read and checked (nothing written): the section, the
    teacher's and the student's entries (the baselines' too), the base model and the models
    compared."""
    from sb3_synagent.algos import DAggerPPO
    from sb3_synagent.pipeline import coohoi
    from sb3_synagent.pipeline.stage3 import Stage3Settings, dagger_keys
    from sb3_synagent.training.devices import resolve_device
    from sb3_synagent.training.pretrained import resolve
    from sb3_synagent.training.run import ALGOS
    from sb3_synagent.training.runs import RunInfo
    from sb3_synagent.training.zoo import check_entry

    conf, out = Path(conf), Path(out)
    raw = read_zoo_file(conf)
    for key in ("steering", PAIR, TRAJ):
        if not isinstance(raw.get(key), dict):
            raise ValueError(f"{conf}: no '{key}' section (the steering pipeline needs it)")
    settings = build_dataclass(SteeringSettings, raw["steering"], str(conf), "steering.")
    check_entry(raw[PAIR], PAIR, ALGOS["mappo"], str(conf))
    check_entry(raw[TRAJ], TRAJ, DAggerPPO, str(conf))
    student = Stage3Settings.from_file(conf)
    budget = int(raw[TRAJ].get("n_timesteps") or 0)
    runs = coohoi.coohoi_entries(raw[TRAJ], dagger_keys(), budget, student.coohoi_solo_share)
    for name, (algo, env_id, variant) in runs.items():
        check_entry(variant, env_id, ALGOS[algo], f"{conf} ({name} run)")
    for spec in (settings.base, *settings.compare):
        try:
            RunInfo.read(resolve(spec))
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"{conf}: field 'steering' names {spec!r}: {exc}") from None
    record = {"entries": raw, "seed": seed}
    return SteeringPlan(
        kind="steering",
        out=out,
        record=record,
        owned=list(OWNED),
        seed=seed,
        device=resolve_device(device),
        resolved={"routes": list(settings.routes), "base": settings.base},
        conf=conf,
        settings=settings,
        teacher_entry=raw[PAIR],
        raw=raw,
    )


def run_steering(conf, out, seed=0, progress=True, overwrite=False, device="auto") -> Path:
    """:func:`plan_steering`, then the four phases into ``out``; returns it."""
    return run_plan(plan_steering(conf, out, seed, device), execute_steering, overwrite, progress)


def make_starts(
    out: Path,
    seed: int,
    pairs: int,
    objects,
    routes,
    speeds,
    seconds,
    lead,
    progress: bool,
    retarget: RetargetConfig,
    before_set_down: bool = False,
) -> Path:
    """Synthesise, retarget (pairs, with ``retarget``) and excerpt (``before_set_down``: each
    excerpt ending where the box starts back to the floor): ``out/{people,agent,clips}``, each
    phase skipped where its dataset is there (every one is moved into place whole)."""
    from sb3_synagent.motion.dataset import MANIFEST
    from sb3_synagent.motion.excerpt import excerpt_dataset
    from sb3_synagent.motion.synthetic import synthesize
    from sb3_synagent.retarget.batch import retarget_dataset

    people, agent, clips = out / "people", out / "agent", out / "clips"
    if not (people / MANIFEST).exists():
        synthesize(
            people,
            seed=seed,
            solo_per_subject=0,
            pairs=pairs,
            pair_objects=objects,
            routes=routes,
            branch_speeds=speeds,
            progress=progress,
        )
    if not (agent / MANIFEST).exists():
        report = retarget_dataset(
            people,
            agent,
            None,
            retarget,
            None,
            2,
            True,
            progress=progress,
        )
        if report.failures:
            print(f"retargeting: {len(report.failures)} clip(s) failed: {report.failures}")
    if not (clips / MANIFEST).exists():
        excerpt_dataset(agent, clips, seconds, lead, before_set_down=before_set_down)
    return clips


def teacher_filter(teacher: Path, dataset: Path) -> dict[str, Any]:
    """Every clip tracked by the teacher from frame 0: lengths, their mean, and the clips held
    at least as long as the mean (the longest one where none is)."""
    from sb3_synagent.envs import make_scene
    from sb3_synagent.eval.imitation import eval_kwargs, evaluate
    from sb3_synagent.training.runs import RunInfo, actor_from_run

    info = RunInfo.read(teacher)
    env = make_scene(info.env_id, **{**eval_kwargs(info.env_kwargs), "dataset": str(dataset)})
    episodes = evaluate(env, actor_from_run(teacher, env, "teacher"), progress=True)
    env.close()
    lengths = {e.clip: int(e.length) for e in episodes}
    mean = float(np.mean(list(lengths.values())))
    kept = [c for c, n in lengths.items() if n >= mean] or [max(lengths, key=lengths.__getitem__)]
    return {"lengths": lengths, "mean": mean, "kept": kept}


def teacher_groups(dataset: Path, how: str) -> dict[str, list[str] | None]:
    """The teachers' names and clips: ``one`` teacher (``teacher``) for all (None), or
    ``per_pair``: one per pair of people (the clips' ``meta["people"]``, which the synthetic
    generator records), named ``<name>+<name>``, in the dataset's order."""
    from sb3_synagent.motion.dataset import Dataset

    if how == "one":
        return {"teacher": None}
    ds = Dataset.load(dataset)
    groups: dict[str, list[str]] = {}
    for entry in ds.clips:
        people = ds.clip(entry.name).meta.get("people")
        if not people:
            raise ValueError(
                f"{dataset}: clip '{entry.name}' has no 'people' in its meta (made before the "
                "generator recorded them?): 'teachers: per_pair' groups clips by it; make the "
                "data again or use 'teachers: one'"
            )
        groups.setdefault("+".join(map(str, people)), []).append(entry.name)
    return {name: members for name, members in groups.items()}


def merge_filters(reports: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """One filter report from each teacher's (:func:`teacher_filter`, on its own clips): every
    length, their mean, the clips some teacher kept (each by its own mean), and per teacher
    its mean and kept clips."""
    lengths = {c: n for r in reports.values() for c, n in r["lengths"].items()}
    kept = [c for c in lengths if any(c in r["kept"] for r in reports.values())]
    mean = float(np.mean(list(lengths.values())))
    per = {name: {"mean": r["mean"], "kept": r["kept"]} for name, r in reports.items()}
    return {"lengths": lengths, "mean": mean, "kept": kept, "teachers": per}


def filter_markdown(report: dict[str, Any]) -> str:
    lines = ["# The teacher from frame 0, per clip", "", "| clip | steps held | kept |"]
    lines.append("|---|---|---|")
    for clip, n in report["lengths"].items():
        lines.append(f"| {clip} | {n} | {'yes' if clip in report['kept'] else 'no'} |")
    lines += ["", f"Mean {report['mean']:.1f} steps; kept {len(report['kept'])} clips."]
    per = report.get("teachers") or {}
    if len(per) > 1:  # each teacher keeps its own clips held at least its own mean
        lines += [f"- {n}: mean {t['mean']:.1f}, kept {len(t['kept'])}" for n, t in per.items()]
    lines.append("")
    return "\n".join(lines)


def execute_steering(plan: SteeringPlan, progress: bool = True) -> Path:
    """The four phases as planned, each skipped where its result is there."""
    from sb3_synagent.pipeline.runs import train_or_resume
    from sb3_synagent.pipeline.stage3 import run_stage3
    from sb3_synagent.pipeline.starts import continue_from
    from sb3_synagent.training.pretrained import resolve

    out, s = plan.out, plan.settings
    clips = make_starts(
        out,
        s.seed,
        s.pairs,
        s.pair_objects,
        s.routes,
        s.speeds,
        s.excerpt_seconds,
        s.excerpt_lead,
        progress,
        s.retarget_config(),
        s.excerpt_before_set_down,
    )
    teacher_conf = out / "configs" / "teacher.yml"
    atomic_write_text(teacher_conf, yaml.safe_dump({PAIR: plan.teacher_entry}, sort_keys=False))
    teachers = {
        name: train_or_resume(
            out / "teacher" if members is None else out / "teachers" / name,
            algo="mappo",
            env_id=PAIR,
            conf=teacher_conf,
            seed=plan.seed,
            env_overrides={
                "dataset": str(clips.resolve()),
                **({} if members is None else {"clips": members}),
            },
            progress=progress,
            init=continue_from(resolve(s.base)),
            device=plan.device,
        )
        for name, members in teacher_groups(clips, s.teachers).items()
    }
    if not (out / "filter.json").exists():
        report = merge_filters({n: teacher_filter(t, clips.resolve()) for n, t in teachers.items()})
        atomic_write_text(out / "filter.md", filter_markdown(report))
        atomic_write_json(out / "filter.json", report)
    kept = json.loads((out / "filter.json").read_text())["kept"]
    student = dict(plan.raw[TRAJ])
    if s.student_clips == "kept":
        student["env_kwargs"] = {**(student.get("env_kwargs") or {}), "clips": kept}
    student_conf = out / "configs" / "stage3.yml"
    atomic_write_text(
        student_conf,
        yaml.safe_dump({"stage3": plan.raw.get("stage3") or {}, TRAJ: student}, sort_keys=False),
    )
    stage3 = run_stage3(
        list(teachers.values()),
        clips,
        student_conf,
        out / "stage3",
        plan.seed,
        progress,
        device=plan.device,
    )
    table = heldout_table(plan, stage3, progress)
    summary = {**plan.record, "settings": asdict(s), "kept": kept, "heldout": table}
    atomic_write_json(out / "steering.json", {**summary, **provenance(seed=plan.seed)})
    return out


def heldout_table(plan: SteeringPlan, stage3: Path, progress: bool) -> dict[str, list[dict]]:
    """The held-out starts made, then every actor along the held-out paths from them:
    ``heldout/control.{csv,json,md,png}`` and ``control.kinds.md``."""
    from sb3_synagent.envs import make_scene
    from sb3_synagent.eval.actors import ZeroAction
    from sb3_synagent.eval.control import evaluate_control
    from sb3_synagent.eval.imitation import eval_kwargs
    from sb3_synagent.eval.steering import HELDOUT_PATHS
    from sb3_synagent.pipeline.stage3 import LABELS, untrained_actor
    from sb3_synagent.training.pretrained import resolve
    from sb3_synagent.training.runs import RunInfo, actor_from_run

    s, where = plan.settings, plan.out / "heldout"
    out = where / "control"
    if prefixed(out, ".kinds.md").exists():
        return json.loads(prefixed(out, ".json").read_text())["tables"]
    starts = make_starts(
        where,
        s.heldout_seed,
        s.heldout_pairs,
        s.pair_objects,
        [s.heldout_route],
        [s.heldout_speed],
        s.heldout_seconds,
        s.heldout_lead,
        progress,
        s.retarget_config(),  # the held-out starts made as the training data are
    )
    pace = (s.heldout_speed, s.heldout_hold, s.heldout_accel)
    threshold = float((plan.raw.get("stage3") or {}).get("threshold", 0.3))

    def new(clip: str) -> bool:  # no held-out start was trained on
        return False

    trained = json.loads((stage3 / "stage3.json").read_text())["runs"]  # student first
    models = {LABELS.get(k, k): Path(v) for k, v in trained.items()}
    models.update({spec: resolve(spec) for spec in s.compare})
    episodes: dict[str, list] = {}
    for label, run in models.items():
        info = RunInfo.read(run)
        kwargs = {**eval_kwargs(info.env_kwargs), "dataset": str(starts.resolve())}
        kwargs.pop("clips", None)
        env = make_scene(info.env_id, **kwargs)
        actors = {label: actor_from_run(run, env, label, device=plan.device)}
        if label == LABELS["student"]:
            actors[LABELS["zero"]] = ZeroAction(LABELS["zero"])
            actors[LABELS["untrained"]] = untrained_actor(run, env, plan.seed)
        for name, actor in actors.items():
            episodes[name] = evaluate_control(
                env, actor, None, HELDOUT_PATHS, *pace, progress=progress, trained=new
            )
        env.close()
    return write_tables(episodes, out, threshold)


def write_tables(episodes: dict[str, list], out: Path, threshold: float) -> dict[str, list]:
    """Control episodes per method as ``out.{csv,json,md}`` (every threshold and
    ``threshold``), ``out.png`` (bars), ``out.kinds.md`` (per kind of path) and
    ``out.starts.md`` (per start, with how long its episodes lasted): what the
    held-out phase and ``synagent eval control`` write; returns the tables."""
    from sb3_synagent.eval.control import control_table, control_thresholds, write_control
    from sb3_synagent.eval.steering import format_kinds, kind_rows, start_rows
    from sb3_synagent.pipeline.plots import plot_control

    tables = {m: control_table(e, control_thresholds(threshold)) for m, e in episodes.items()}
    write_control(tables, episodes, out, threshold)
    plot_control(episodes, prefixed(out, ".png"), threshold)
    kinds = {m: kind_rows(e, threshold) for m, e in episodes.items()}
    atomic_write_text(prefixed(out, ".kinds.md"), format_kinds(kinds, threshold))
    starts = {m: start_rows(e, threshold) for m, e in episodes.items()}
    atomic_write_text(prefixed(out, ".starts.md"), format_kinds(starts, threshold, "start"))
    return tables
