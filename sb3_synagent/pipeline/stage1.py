"""Stage I: solo imitation -> duplicated agents -> two agents sharing the solo actor (MAPPO).

Per group of single-person clips (each subset, or all together):

1. ``solo/``: PPO on ``SynAgent/SoloImitation-v0`` (the file's entry for that id);
   optionally train-to-filter rounds drop the clips it cannot learn (``filter.json``).
2. ``duo/``: MAPPO on ``SynAgent/DuoImitation-v0`` (the clips duplicated into two agents,
   agent-agent collisions off), its actor and critic started from the solo policy's weights
   (:func:`~sb3_synagent.policies.transfer.transfer_weights`) and its observation statistics
   from the solo run's, so both agents start as the solo policy and train jointly.
3. ``imitation.*``: the paper's imitation table on the duplicated scene for the MAPPO policy,
   the InterMimic-style baseline (the solo policy acting each agent on its own) and open-loop
   PD tracking.

The configuration is one zoo file with an entry per scene id and a ``stage1:`` section
(:class:`Stage1Settings`). A killed stage resumes: finished runs are kept, a started one
continues from its checkpoint.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from sb3_synagent.callbacks.filtering import TrainToFilter
from sb3_synagent.callbacks.warmup import CriticWarmup
from sb3_synagent.common.io import atomic_write_json, atomic_write_text
from sb3_synagent.common.provenance import provenance
from sb3_synagent.common.schema import (
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    build_dataclass,
)
from sb3_synagent.envs import make_scene
from sb3_synagent.eval.actors import ReferencePD
from sb3_synagent.eval.imitation import eval_kwargs, evaluate, imitation_table, write_tables
from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.pipeline.plan import StagePlan, run_plan
from sb3_synagent.pipeline.runs import dataset_fingerprint, subset_groups, train_or_resume
from sb3_synagent.pipeline.starts import (
    continue_from,
    noise_in_radians,
    start_at_reference_pd,
    start_from_solo,
)
from sb3_synagent.training.run import train
from sb3_synagent.training.runs import RunInfo, actor_from_run
from sb3_synagent.training.zoo import read_zoo_file

SOLO, DUO = "SynAgent/SoloImitation-v0", "SynAgent/DuoImitation-v0"
METHODS = ("SynAgent MAPPO", "InterMimic-style", "reference PD")


@dataclass(frozen=True)
class Stage1Settings:
    """The ``stage1:`` section of a Stage I file.

    :param per_subset: one solo policy and one duo policy per subset (the paper), or one for
        all clips together
    :param subsets: only these subsets (default: every subset with one-person clips)
    :param clips: only these clips
    :param eval_freq: environment steps between evaluations from frame 0 (``evaluations.csv``)
    :param filter_rounds: train-to-filter rounds after the solo run (0 = off): the first on
        the solo policy as trained, each later one after ``filter_round_steps`` more steps
        on the kept clips
    :param filter_round_steps: solo training steps between filtering rounds
    :param filter_tolerance: the filter stops when the mean episode length moves less (steps)
    :param warm_start_samples: before the solo run's PPO, clone open-loop PD tracking of the
        reference from this many of its (state, action) pairs (0 = off); for absolute PD
        targets this starts the policy where a residual one starts, at the reference
    :param warm_start_epochs: passes over those samples
    :param warm_start_noise: the samples come in equal parts from tracking with each of these
        levels of action noise (radians of PD target on every joint; DART): the clone then
        holds the reference on the states a noisy policy visits, not only on the reference's
    :param noise_radians: the solo policy's initial exploration noise in radians of PD target
        on every joint (each action dimension's ``log_std`` set to log(noise / its radians per
        unit action)); None keeps the file's ``log_std_init``. With absolute targets a unit of
        action is half a joint's range (0.17-2.6 rad here), so one ``log_std`` for all joints
        shakes the shoulders fifteen times more than the ankles
    :param critic_warmup_steps: the solo run's updates up to this many steps train the critic
        only, the actor frozen (:class:`~sb3_synagent.callbacks.warmup.CriticWarmup`), so an
        untrained critic does not pull a warm-started actor off its clone (0 = off; the tiny
        configs do without: a clone from noisy tracking was not pulled off, see the README)
    """

    per_subset: bool = True
    subsets: tuple[str, ...] | None = None
    clips: tuple[str, ...] | None = None
    eval_freq: PositiveInt = 50_000
    filter_rounds: NonNegativeInt = 0
    filter_round_steps: PositiveInt = 50_000
    filter_tolerance: NonNegativeFloat = 2.0
    warm_start_samples: NonNegativeInt = 0
    warm_start_epochs: PositiveInt = 20
    warm_start_noise: tuple[NonNegativeFloat, ...] = (0.0, 0.02, 0.05)
    noise_radians: PositiveFloat | None = None
    critic_warmup_steps: NonNegativeInt = 0

    def __post_init__(self):
        if not self.warm_start_noise:
            raise ValueError("field 'warm_start_noise' needs at least one level (0.0: none)")

    @classmethod
    def from_file(cls, path: str | Path) -> Stage1Settings:
        """The file's ``stage1:`` section, every value checked against its field's type; the
        file must also have entries for both scenes (or a ``default``)."""
        path = Path(path)
        data = read_zoo_file(path)
        raw = data.get("stage1") or {}
        for key in (SOLO, DUO):
            if key not in data and "default" not in data:
                raise KeyError(f"{path}: no entry '{key}': Stage I trains both scenes")
        return build_dataclass(cls, raw, str(path), "stage1.")


def clip_groups(dataset: str | Path, settings: Stage1Settings) -> dict[str, list[str]]:
    """Group name -> the one-person clips Stage I trains on."""
    ds = Dataset.load(dataset)
    entries = [
        e
        for e in ds.clips
        if e.n_agents == 1
        and (settings.subsets is None or e.subset in settings.subsets)
        and (settings.clips is None or e.name in settings.clips)
    ]
    if not entries:
        raise ValueError(
            f"{dataset}: no one-person clips to train Stage I on (subsets "
            f"{settings.subsets or 'all'}, clips {settings.clips or 'all'})"
        )
    return subset_groups(entries, settings.per_subset)


def solo_init(settings: Stage1Settings, run_dir: Path, seed: int):
    """The solo run's ``init`` from the settings (warm start, noise), or None."""
    steps = []
    if settings.warm_start_samples > 0:
        steps.append(
            start_at_reference_pd(
                settings.warm_start_samples,
                settings.warm_start_epochs,
                run_dir,
                seed,
                settings.warm_start_noise,
            )
        )
    if settings.noise_radians is not None:
        steps.append(noise_in_radians(settings.noise_radians))
    if not steps:
        return None

    def init(model) -> None:
        for step in steps:
            step(model)

    return init


def solo_callbacks(settings: Stage1Settings) -> list:
    """The solo run's extra callbacks from the settings (the critic warm-up)."""
    steps = settings.critic_warmup_steps
    return [CriticWarmup(steps)] if steps > 0 else []


def train_to_filter(
    solo_dir: Path,
    conf: Path,
    clips: list[str],
    env: dict,
    settings: Stage1Settings,
    seed: int,
    progress: bool,
    device: str = "auto",
) -> list[str]:
    """The train-to-filter driver: continue the solo run in ``solo_filter/`` with the
    :class:`~sb3_synagent.callbacks.filtering.TrainToFilter` callback and write its report
    (``filter.json``, ``filter.md``: each round's episode lengths, mean, and the clips dropped
    and why); returns the kept clips."""
    report = solo_dir.parent / "filter.json"
    if report.exists():
        return json.loads(report.read_text())["kept"]
    fdir = solo_dir.parent / "solo_filter"
    callback = TrainToFilter(
        SOLO,
        env,
        settings.filter_round_steps,
        clips,
        settings.filter_tolerance,
        settings.filter_rounds,
    )
    steps = settings.filter_round_steps * (settings.filter_rounds - 1) + 1
    if fdir.exists():
        shutil.rmtree(fdir)
    train(
        "ppo",
        SOLO,
        conf,
        steps,
        seed,
        env_overrides=env,
        run_dir=fdir,
        init=continue_from(solo_dir),
        callbacks=[callback],
        progress=progress,
        device=device,
    )
    kept = callback.pool
    atomic_write_json(
        report,
        {
            "rounds": callback.rounds,
            "kept": kept,
            "settled": callback.settled,
            "tolerance": settings.filter_tolerance,
        },
    )
    atomic_write_text(report.with_suffix(".md"), filter_report(callback.rounds, kept))
    return kept


def filter_report(rounds: list[dict], kept: list[str]) -> str:
    """Markdown: per round, the mean episode length and each dropped clip with its reason."""
    lines = ["# Train-to-filter", ""]
    for r in rounds:
        lines.append(
            f"## Round {r['round']} (after {r['timesteps']:,} steps): mean episode "
            f"length {r['mean_length']:.1f}" + (" - settled" if r["settled"] else "")
        )
        lines += [f"- dropped {c}: {why}" for c, why in r["dropped"].items()] or ["- none dropped"]
        lines.append("")
    lines.append(f"Kept ({len(kept)}): {', '.join(kept)}")
    return "\n".join(lines) + "\n"


def evaluate_group(duo_dir: Path, solo_dir: Path, clips: list[str]) -> tuple[dict, dict]:
    """Imitation tables of the MAPPO policy, the InterMimic-style baseline (the solo policy
    on each agent) and PD tracking on the duo run's scene, every clip from frame 0 to its end;
    returns (tables, episodes)."""
    env = make_scene(DUO, **{**eval_kwargs(RunInfo.read(duo_dir).env_kwargs), "clips": clips})
    actors = {
        METHODS[0]: actor_from_run(duo_dir, env),
        METHODS[1]: actor_from_run(solo_dir, env),
        METHODS[2]: ReferencePD(),
    }
    episodes = {m: evaluate(env, a, clips) for m, a in actors.items()}
    env.close()
    return {m: imitation_table(e) for m, e in episodes.items()}, episodes


def stage1_settings(
    dataset: Path,
    conf: Path,
    seed: int,
    env_overrides: dict[str, Any],
    steps: tuple[int, int] | None,
    settings: Stage1Settings,
) -> dict[str, Any]:
    """Everything that decides a Stage I folder's results, checked: the dataset (its resolved
    path and the hash of its manifest), both scenes' entries as written, the ``stage1:``
    section, the seed, the steps and the environment options (every value checked against its
    type before anything is made)."""
    from stable_baselines3 import PPO

    from sb3_synagent.algos import MAPPO
    from sb3_synagent.envs.registry import scene_config
    from sb3_synagent.training.zoo import load_entry

    entries = {}
    for env_id, algo in ((SOLO, PPO), (DUO, MAPPO)):
        entry = load_entry(conf, env_id, algo)
        scene_config(env_id, **{**entry.env_kwargs, **env_overrides, "dataset": str(dataset)})
        entries[env_id] = entry.raw
    return {
        "dataset": str(dataset),
        "dataset_content": dataset_fingerprint(dataset),
        "entries": entries,
        "stage1": asdict(settings),
        "seed": seed,
        "steps": list(steps) if steps else None,
        "env_overrides": env_overrides,
    }


@dataclass(kw_only=True)
class Stage1Plan(StagePlan):
    """Stage I resolved: the settings, the clip groups and the scene options."""

    conf: Path
    dataset: Path
    settings: Stage1Settings
    groups: dict[str, list[str]]
    env_overrides: dict[str, Any]
    steps: tuple[int, int] | None


def plan_stage1(
    dataset: str | Path,
    conf: str | Path,
    out: str | Path,
    seed: int = 0,
    env_overrides: dict[str, Any] | None = None,
    steps: tuple[int, int] | None = None,
    clips: list[str] | None = None,
    device: str = "auto",
) -> Stage1Plan:
    """Every input read and checked (nothing written)."""
    from sb3_synagent.training.devices import resolve_device

    device = resolve_device(device)
    conf, out = Path(conf), Path(out)
    dataset = Path(dataset).expanduser().resolve()
    env_overrides = dict(env_overrides or {})
    settings = Stage1Settings.from_file(conf)
    if clips:
        settings = replace(settings, clips=tuple(clips))
    groups = clip_groups(dataset, settings)
    record = stage1_settings(dataset, conf, seed, env_overrides, steps, settings)
    tables = ["imitation.csv", "imitation.json", "imitation.md"]
    return Stage1Plan(
        kind="stage1",
        out=out,
        record=record,
        owned=[*groups, "stage1.json", "curves.png", *tables],
        seed=seed,
        device=device,
        resolved={"groups": {g: len(n) for g, n in groups.items()}},
        conf=conf,
        dataset=dataset,
        settings=settings,
        groups=groups,
        env_overrides=env_overrides,
        steps=steps,
    )


def run_stage1(
    dataset: str | Path,
    conf: str | Path,
    out: str | Path,
    seed: int = 0,
    env_overrides: dict[str, Any] | None = None,
    progress: bool = True,
    steps: tuple[int, int] | None = None,
    clips: list[str] | None = None,
    overwrite: bool = False,
    device: str = "auto",
) -> Path:
    """Run Stage I into ``out`` and return it (``stage1.json``, ``imitation.{csv,json,md}``,
    ``curves.png``, a folder per group).

    Everything is checked first (:func:`plan_stage1`). A rerun into the same folder with the
    same settings continues it (finished runs kept, a started one resumed); with other
    settings it is refused, showing the difference
    (:func:`~sb3_synagent.common.folders.claim_folder`), unless ``overwrite``.

    :param steps: (solo, duo) environment steps instead of the file's ``n_timesteps``
    :param clips: train only these clips (instead of the file's ``stage1.clips``)
    """
    plan = plan_stage1(dataset, conf, out, seed, env_overrides, steps, clips, device)
    return run_plan(plan, execute_stage1, overwrite, progress)


def execute_stage1(plan: Stage1Plan, progress: bool = True) -> Path:
    """Every group's runs and tables, as planned, into the claimed folder."""
    from sb3_synagent.pipeline.plots import last_timesteps, plot_curves

    out, seed, conf, dataset = plan.out, plan.seed, plan.conf, plan.dataset
    settings, groups, steps = plan.settings, plan.groups, plan.steps
    env_overrides = plan.env_overrides
    summary = {
        "dataset": str(dataset),
        "conf": str(conf),
        "seed": seed,
        "steps": steps,
        "settings": asdict(settings),
        "env_overrides": env_overrides,
        "groups": {},
        **provenance(seed=seed),
    }
    all_episodes: dict[str, list] = {m: [] for m in METHODS}
    for group, names in groups.items():
        gdir = out / group
        env = {**(env_overrides or {}), "dataset": str(dataset), "clips": names}
        common = dict(
            conf=conf,
            seed=seed,
            env_overrides=env,
            eval_freq=settings.eval_freq,
            progress=progress,
            device=plan.device,
        )
        solo = train_or_resume(
            gdir / "solo",
            algo="ppo",
            env_id=SOLO,
            init=solo_init(settings, gdir / "solo", seed),
            callbacks=solo_callbacks(settings),
            n_timesteps=steps[0] if steps else None,
            **common,
        )
        kept = names
        if settings.filter_rounds > 0:
            kept = train_to_filter(solo, conf, names, env, settings, seed, progress, plan.device)
            solo = gdir / "solo_filter"
            env = {**env, "clips": kept}
            common["env_overrides"] = env
        train_or_resume(
            gdir / "duo",
            algo="mappo",
            env_id=DUO,
            init=start_from_solo(solo),
            n_timesteps=steps[1] if steps else None,
            **common,
        )
        tables, episodes = evaluate_group(gdir / "duo", solo, kept)
        write_tables(tables, episodes, gdir / "imitation")
        for m in METHODS:
            all_episodes[m].extend(episodes[m])
        summary["groups"][group] = {
            "clips": names,
            "kept": kept,
            "solo": str(solo),
            "duo": str(gdir / "duo"),
        }
    tables = {m: imitation_table(e) for m, e in all_episodes.items()}
    write_tables(tables, all_episodes, out / "imitation")
    curves = {f"{g} {k}": out / g / k / "evaluations.csv" for g in groups for k in ("solo", "duo")}
    plot_curves(
        curves,
        out / "curves.png",
        {f"{g} duo": last_timesteps(out / g / "solo" / "evaluations.csv") for g in groups},
    )
    atomic_write_json(out / "stage1.json", summary)
    return out
