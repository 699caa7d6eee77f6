"""Stage II: the Stage I teachers distilled into one base model by DAgger, then adapted.

``base/``: DAgger-PPO (:class:`~sb3_synagent.algos.dagger.DAggerPPO`) on
``SynAgent/DuoImitation-v0`` over every teacher's clips, the student from random weights,
each slot labelled by the teacher of its clip's group. The file's entry for that id holds the
schedule (with ``schedule: intermimic`` and ``bc_rounds`` past the run's rounds the student
learns by DAgger only: BC on the states it and its teachers visit, no PPO). Then
``distillation.{json,md}``: every clip from frame 0 for the base model and for its teacher,
per teacher group (episode length, completed clips), and ``bc.png``: the BC error and the
teacher probability along training.

With a two-person dataset (``pairs``), part 2 (:mod:`~sb3_synagent.pipeline.adaptation`):
``adapt/<group>/<init>/`` MAPPO runs on ``SynAgent/PairImitation-v0`` from the base model, from
scratch and from one teacher, then ``adaptation.{csv,json,md}`` (those runs, the zero-shot base
model, the InterMimic-style baseline and PD tracking on every pair clip) and
``adaptation_curves.png``. A killed stage resumes (each run continues from its checkpoint); a
rerun into a folder made with other settings (teachers, data, file, seed, steps) is refused.
"""

from __future__ import annotations

import csv
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_synagent.callbacks.dagger import DAggerSchedule
from sb3_synagent.common.io import atomic_write_json, atomic_write_text
from sb3_synagent.common.provenance import provenance
from sb3_synagent.common.schema import NonNegativeInt, PositiveInt, build_dataclass
from sb3_synagent.envs import make_scene
from sb3_synagent.envs.registry import SCENES, scene_config
from sb3_synagent.eval.imitation import EpisodeResult, eval_kwargs, evaluate, imitation_table
from sb3_synagent.pipeline.adaptation import (
    CENTRAL,
    INITS,
    LABELS,
    PAIR,
    Init,
    adapt_group,
    evaluate_group,
    last_evaluations,
    pair_groups,
)
from sb3_synagent.pipeline.plan import StagePlan, run_plan
from sb3_synagent.pipeline.runs import (
    dataset_fingerprint,
    scene_teacher_bank,
    teacher_records,
    train_or_resume,
)
from sb3_synagent.training.runs import RunInfo, actor_from_run
from sb3_synagent.training.teachers import TeacherRun, teacher_runs
from sb3_synagent.training.zoo import load_entry, read_zoo_file

DUO = "SynAgent/DuoImitation-v0"


@dataclass(frozen=True)
class Stage2Settings:
    """The ``stage2:`` section of a Stage II file.

    :param eval_freq: environment steps between evaluations from frame 0 (``evaluations.csv``)
    :param pair_per_subset: one adaptation per two-person subset (the paper's pi^m), or one
        for all pair clips together
    :param inits: the adaptation runs' starts (``base``, ``scratch``, ``teacher``)
    :param centralised: also the centralised-control run (needs an entry for
        ``SynAgent/PairImitationCentral-v0``, PPO)
    :param refit_steps: with a value > 0, the ``base`` and ``teacher`` starts act this many
        steps on the pair scenes first, and their observation statistics are re-fitted to
        what they met, the change folded into their first layers so they act the same
        (``refit.json`` in the run folder); 0: they keep the statistics they were trained with
    """

    eval_freq: PositiveInt = 50_000
    pair_per_subset: bool = True
    inits: tuple[Init, ...] = INITS
    centralised: bool = True
    refit_steps: NonNegativeInt = 0

    def __post_init__(self):
        if not self.inits:
            raise ValueError("field 'inits' needs at least one of base, scratch, teacher")

    @classmethod
    def from_file(cls, path: str | Path) -> Stage2Settings:
        data = read_zoo_file(path)
        if DUO not in data and "default" not in data:
            raise KeyError(f"{path}: no entry '{DUO}': the base model is distilled on it")
        return build_dataclass(cls, data.get("stage2") or {}, str(path), "stage2.")


def distillation_rows(
    episodes: dict[str, dict[str, list[EpisodeResult]]],
) -> list[dict[str, Any]]:
    """Per teacher group: the teacher's and the base model's mean episode length, the length
    ratio, the clips each completes and the teacher's completed clips the base model misses."""
    rows = []
    for group, by in episodes.items():
        t, b = by["teacher"], by["base"]
        t_len, b_len = float(np.mean([e.length for e in t])), float(np.mean([e.length for e in b]))
        t_done = sorted(e.clip for e in t if e.success)
        b_done = sorted(e.clip for e in b if e.success)
        rows.append(
            {
                "group": group,
                "clips": len(t),
                "teacher_ep_len": t_len,
                "base_ep_len": b_len,
                "length_ratio": b_len / t_len if t_len else float("nan"),
                "teacher_completed": t_done,
                "base_completed": b_done,
                "missed": sorted(set(t_done) - set(b_done)),
            }
        )
    return rows


def distillation_markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| teacher group | clips | teacher Ep. Len. | base Ep. Len. | ratio | teacher completes "
        "| base completes | missed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['group']} | {r['clips']} | {r['teacher_ep_len']:.1f} | "
            f"{r['base_ep_len']:.1f} | {r['length_ratio']:.2f} | "
            f"{', '.join(r['teacher_completed']) or '-'} | "
            f"{', '.join(r['base_completed']) or '-'} | {', '.join(r['missed']) or '-'} |"
        )
    return "\n".join(lines) + "\n"


def plot_bc(run_dir: Path, out: Path) -> Path | None:
    """The BC error (unweighted) and the teacher probability along training (every
    ``progress*.csv`` of the run, resumed parts included)."""
    rows: list[dict[str, str]] = []
    for path in sorted(run_dir.glob("progress*.csv")):
        with open(path, newline="") as f:
            rows += list(csv.DictReader(f))
    pts = [
        (int(float(r["time/total_timesteps"])), float(r["train/bc_mse"]), float(r["dagger/beta"]))
        for r in rows
        if r.get("train/bc_mse") and r.get("dagger/beta") and r.get("time/total_timesteps")
    ]
    if not pts:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts.sort()
    steps, bc, beta = zip(*pts)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.semilogy(steps, bc, marker=".", label="BC error (sum over action dims)")
    ax.set_xlabel("agent steps")
    ax.set_ylabel("BC error")
    ax.grid(alpha=0.3)
    twin = ax.twinx()
    twin.plot(steps, beta, color="C1", ls="--", label="teacher probability beta")
    twin.set_ylabel("beta")
    twin.set_ylim(-0.05, 1.05)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = twin.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper right", fontsize=7)
    fig.tight_layout()
    tmp = out.with_name(f".{out.stem}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out


def _evaluate(base: Path, teachers: list[TeacherRun]) -> dict[str, dict[str, list]]:
    env_kwargs = eval_kwargs(RunInfo.read(base).env_kwargs)
    out = {}
    for t in teachers:
        env = make_scene(DUO, **{**env_kwargs, "clips": list(t.clips)})
        out[t.name] = {
            "teacher": evaluate(env, actor_from_run(t.run, env), t.clips),
            "base": evaluate(env, actor_from_run(base, env), t.clips),
        }
        env.close()
    return out


@dataclass(kw_only=True)
class Stage2Plan(StagePlan):
    """Stage II resolved: the settings, the teachers (their bank built, so every weight file
    was read), the distillation's entry and scene options and, with pairs, the pair dataset
    and its groups."""

    conf: Path
    dataset: Path
    settings: Stage2Settings
    runs: list[TeacherRun]
    bank: Any
    clips: list[str]
    steps: int | None
    pairs: Path | None
    pair_groups: dict[str, list[str]]
    adapt_steps: int | None


def plan_stage2(
    teachers: list[str | Path],
    dataset: str | Path,
    conf: str | Path,
    out: str | Path,
    seed: int = 0,
    steps: int | None = None,
    pairs: str | Path | None = None,
    adapt_steps: int | None = None,
    device: str = "auto",
) -> Stage2Plan:
    """Every input of both parts read and checked (nothing written)."""
    from sb3_synagent.training.devices import resolve_device

    device = resolve_device(device)
    from sb3_synagent.algos import DAggerPPO

    conf, out = Path(conf), Path(out)
    dataset = Path(dataset).expanduser().resolve()
    settings = Stage2Settings.from_file(conf)
    runs = teacher_runs(teachers, dataset)
    clips = sorted({c for t in runs for c in t.clips})
    entry = load_entry(conf, DUO, DAggerPPO)
    env_kwargs = {**entry.env_kwargs, "dataset": str(dataset), "clips": clips}
    scene_config(DUO, **env_kwargs)  # every option checked before anything is made
    record: dict[str, Any] = {
        "dataset": str(dataset),
        "dataset_content": dataset_fingerprint(dataset),
        "entry": entry.raw,
        "stage2": asdict(settings),
        "seed": seed,
        "steps": steps,
        "teachers": teacher_records(runs),
    }
    groups: dict[str, list[str]] = {}
    if pairs is not None:
        from sb3_synagent.algos import MAPPO

        pairs = Path(pairs).expanduser().resolve()
        groups = pair_groups(pairs, settings.pair_per_subset)  # two-person clips, now
        pair_entry = load_entry(conf, PAIR, MAPPO)
        scene_config(PAIR, **{**pair_entry.env_kwargs, "dataset": str(pairs)})
        record["pairs"] = {
            "dataset": str(pairs),
            "dataset_content": dataset_fingerprint(pairs),
            "entry": pair_entry.raw,
            "steps": adapt_steps,
        }
        if settings.centralised:
            from stable_baselines3 import PPO

            central = load_entry(conf, CENTRAL, PPO)
            scene_config(CENTRAL, **{**central.env_kwargs, "dataset": str(pairs)})
            record["pairs"]["central_entry"] = central.raw
    bank = scene_teacher_bank(runs, DUO, env_kwargs, device)
    owned = [
        "base",
        "adapt",
        "stage2.json",
        "distillation.json",
        "distillation.md",
        "bc.png",
        "adaptation.csv",
        "adaptation.json",
        "adaptation.md",
        "adaptation_curves.png",
    ]
    return Stage2Plan(
        kind="stage2",
        out=out,
        record=record,
        owned=owned,
        seed=seed,
        device=device,
        # a folder made before a setting existed continues at that setting's default
        defaults={f"stage2.{k}": v for k, v in asdict(Stage2Settings()).items()},
        resolved={
            "teachers": {t.name: len(t.clips) for t in runs},
            "distillation clips": len(clips),
            "pair groups": {g: len(n) for g, n in groups.items()},
        },
        conf=conf,
        dataset=dataset,
        settings=settings,
        runs=runs,
        bank=bank,
        clips=clips,
        steps=steps,
        pairs=pairs,
        pair_groups=groups,
        adapt_steps=adapt_steps,
    )


def run_stage2(
    teachers: list[str | Path],
    dataset: str | Path,
    conf: str | Path,
    out: str | Path,
    seed: int = 0,
    progress: bool = True,
    steps: int | None = None,
    overwrite: bool = False,
    pairs: str | Path | None = None,
    adapt_steps: int | None = None,
    device: str = "auto",
) -> Path:
    """Distil the ``teachers`` (Stage I folders, run folders or shipped imitation models)
    into ``out/base`` on the one-person ``dataset`` they were trained on, then, given a
    two-person dataset ``pairs``, adapt it; returns ``out`` (``stage2.json``,
    ``distillation.{json,md}``, ``bc.png``, and with ``pairs`` ``adaptation.{csv,json,md}``,
    ``adaptation_curves.png``). Everything is checked first (:func:`plan_stage2`).

    :param steps: agent steps of the distillation (default: the file's ``n_timesteps``)
    :param adapt_steps: agent steps of each adaptation run (default: the file's)"""
    plan = plan_stage2(teachers, dataset, conf, out, seed, steps, pairs, adapt_steps, device)
    return run_plan(plan, execute_stage2, overwrite, progress)


def execute_stage2(plan: Stage2Plan, progress: bool = True) -> Path:
    """Distil, evaluate and (with pairs) adapt, as planned, into the claimed folder."""
    out, seed = plan.out, plan.seed
    base = train_or_resume(
        out / "base",
        algo="dagger",
        env_id=DUO,
        conf=plan.conf,
        seed=seed,
        env_overrides={"dataset": str(plan.dataset), "clips": plan.clips},
        eval_freq=plan.settings.eval_freq,
        progress=progress,
        n_timesteps=plan.steps,
        model_kwargs={"teachers": plan.bank},
        callbacks=[DAggerSchedule()],
        device=plan.device,
    )
    rows = distillation_rows(_evaluate(base, plan.runs))
    atomic_write_json(out / "distillation.json", {"rows": rows})
    atomic_write_text(out / "distillation.md", distillation_markdown(rows))
    plot_bc(base, out / "bc.png")
    summary = {**plan.record, "base": str(base), "distillation": rows, **provenance(seed=seed)}
    if plan.pairs is not None:
        summary["adaptation"] = _adapt(plan, base, progress)
    atomic_write_json(out / "stage2.json", summary)
    return out


def _adapt(plan: Stage2Plan, base: Path, progress: bool) -> dict[str, Any]:
    """Part 2 for every pair group: the runs, the table over all groups, the curves."""
    from sb3_synagent.eval.imitation import write_tables
    from sb3_synagent.pipeline.plots import plot_curves

    settings, out = plan.settings, plan.out
    assert plan.pairs is not None
    teacher = plan.runs[0]
    solo = teacher.solo or teacher.run
    episodes: dict[str, list] = {}
    groups: dict[str, Any] = {}
    curves: dict[str, Path] = {}
    for group, names in plan.pair_groups.items():
        runs = adapt_group(
            out / "adapt" / group,
            names,
            settings.inits,
            base,
            teacher,
            plan.conf,
            plan.pairs,
            plan.seed,
            settings.eval_freq,
            progress,
            plan.adapt_steps,
            settings.centralised,
            settings.refit_steps,
            plan.device,
        )
        for method, eps in evaluate_group(runs, base, solo, names).items():
            episodes.setdefault(method, []).extend(eps)
        groups[group] = {
            "clips": names,
            "runs": {k: str(r) for k, r in runs.items()},
            "last_evaluations": {
                LABELS[k]: last_evaluations(r / "evaluations.csv") for k, r in runs.items()
            },
        }
        curves.update({f"{group} {k}": r / "evaluations.csv" for k, r in runs.items()})
    tables = {m: imitation_table(e) for m, e in episodes.items()}
    write_tables(tables, episodes, out / "adaptation")
    n = SCENES[PAIR]["n_agents"]  # a centralised step acts them all
    central = {name: n for name in curves if name.endswith(" centralised")}
    plot_curves(
        curves,
        out / "adaptation_curves.png",
        scales=central,
        xlabel=f"agent steps (a centralised step, acting all {n} agents, counts as {n})",
    )
    return {"teacher_init": teacher.name, "intermimic_solo": str(solo), "groups": groups}
