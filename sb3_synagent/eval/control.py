"""The paper's trajectory-control metrics (Table 1): where the object ends against where it was
told to go.

Per episode (from frame 0 of a clip, along the clip's own object path or a commanded one,
:mod:`~sb3_synagent.motion.paths`): the final distance of the object to the path's last point
on the ground plane (2-D) and in space (3-D), whether it ended within each threshold (the
table at 0.2, 0.3 and 0.5 m), the steps taken and why the episode ended. Per object (and
over all): trials, mean final distances and success rates. The table's layout is the paper's:
a row per object, each method's Dist. and Succ. side by side.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_synagent.common.io import atomic_write_json, atomic_write_text, prefixed
from sb3_synagent.envs.coop_env import CoopManipulationEnv

Actor = Callable[[CoopManipulationEnv, dict], dict]
THRESHOLDS = (0.2, 0.3, 0.5)
#: Metres: a pair whose every root (pelvis) stands at least this high at the end is standing
#: (a person standing holds it at about 0.9 m; the root-height rule ends an episode at 0.3 m).
STANDING_ROOT = 0.6


def control_thresholds(*asked: float) -> tuple[float, ...]:
    """The standard thresholds and the ones ``asked`` for (any positive metres), sorted."""
    bad = [t for t in asked if not (np.isfinite(t) and t > 0)]
    if bad:
        raise ValueError(f"a success threshold must be a positive number of metres, got {bad[0]}")
    return tuple(sorted({*THRESHOLDS, *(float(t) for t in asked)}))


@dataclass
class ControlEpisode:
    clip: str
    object: str
    trajectory: str  # "clip" (a training clip's own path), "new clip" or a commanded path's name
    steps: int
    planned: int  # steps the path asked for
    final_dist_2d: float  # metres
    final_dist_3d: float
    termination: str
    fell: bool = False  # ended by the root-height rule (an agent down)
    standing: bool = True  # every agent's root at least STANDING_ROOT high at the end


def run_control_episode(
    env: CoopManipulationEnv,
    actor: Actor,
    clip: str,
    path: Any = None,
    name: str = "clip",
    frame_hook: Callable[[CoopManipulationEnv], None] | None = None,
    speed: float = 0.5,
    hold: float = 1.0,
    accel: float = 0.0,
) -> ControlEpisode:
    """One episode of ``clip`` from frame 0 along ``path`` (None: the clip's own object path;
    a shape spec or a way-point file walked at ``speed`` m/s after it, from rest at ``accel``
    m/s^2 where it is > 0, its end held ``hold`` s; or a ``(T, 3)`` array), acted by ``actor``
    to its end; ``frame_hook`` sees the first state and every step's."""
    options = {
        "clip": clip,
        "start": 0,
        "path": path,
        "path_speed": speed,
        "path_hold": hold,
        "path_accel": accel,
    }
    obs, _ = env.reset(options=options)
    if frame_hook is not None:
        frame_hook(env)  # the first state too
    goal = env.ref.object_pos[-1].copy()
    planned, steps = env.ref.n_steps - 1, 0
    while True:
        obs, _, term, trunc, infos = env.step(actor(env, obs))
        steps += 1
        if frame_hook is not None:
            frame_hook(env)
        if any(term.values()) or any(trunc.values()):
            break
    state = env.reader.read()
    final = state.object_pos
    info = next(iter(infos.values()))
    termination = str(info.get("termination"))
    return ControlEpisode(
        clip,
        env.object_name,
        name,
        steps,
        planned,
        float(np.linalg.norm(final[:2] - goal[:2])),
        float(np.linalg.norm(final - goal)),
        termination,
        termination == "root_height",
        bool(np.all(state.body_pos[:, 0, 2] >= STANDING_ROOT)),
    )


def trained_clips(env_kwargs: dict[str, Any], dataset: str | Path) -> Callable[[str], bool]:
    """Whether a clip of ``dataset`` is one a run with these scene options trained on: the
    same dataset folder and, where the run named ``clips`` or a ``subset``, one of those. A run
    that records no dataset (a shipped model) counts every clip as a training one."""
    from sb3_synagent.motion.dataset import Dataset

    own = env_kwargs.get("dataset")
    if own is None:
        return lambda clip: True
    if Path(own).expanduser().resolve() != Path(dataset).expanduser().resolve():
        return lambda clip: False
    names = env_kwargs.get("clips")
    subset = env_kwargs.get("subset")
    if names:
        chosen = set(names)
    elif subset is not None:
        chosen = {e.name for e in Dataset.load(own).clips if e.subset == subset}
    else:
        return lambda clip: True
    return lambda clip: clip in chosen


def evaluate_control(
    env: CoopManipulationEnv,
    actor: Actor,
    clips: Iterable[str] | None = None,
    paths: dict[str, Any] | None = None,
    speed: float = 0.5,
    hold: float = 1.0,
    accel: float = 0.0,
    progress: bool = False,
    trained: Callable[[str], bool] | None = None,
) -> list[ControlEpisode]:
    """Every clip along its own path, and along each of ``paths`` (name -> spec). A clip's own
    path is the trajectory ``"clip"`` when ``trained(clip)`` (or no ``trained`` is given: every
    clip a training one), else ``"new clip"`` (a path not trained on, as the commanded ones)."""
    jobs = [
        (c, None, "clip" if trained is None or trained(c) else "new clip")
        for c in (clips or env.clip_names)
    ]
    own = [c for c, _, _ in jobs]
    jobs += [(c, spec, name) for name, spec in (paths or {}).items() for c in own]
    if progress:
        from tqdm import tqdm

        jobs = tqdm(jobs, desc=f"control {getattr(actor, 'name', '')}".strip(), unit="ep")
    return [
        run_control_episode(env, actor, c, spec, name, speed=speed, hold=hold, accel=accel)
        for c, spec, name in jobs
    ]


def summarize_control(
    episodes: Sequence[ControlEpisode], group: str, thresholds: Sequence[float] = THRESHOLDS
) -> dict:
    """One row: trials, mean final distances, success rates at every threshold."""
    if not episodes:
        raise ValueError(f"no episodes to summarise for '{group}'")
    d2 = np.array([e.final_dist_2d for e in episodes])
    d3 = np.array([e.final_dist_3d for e in episodes])
    row: dict[str, Any] = {
        "group": group,
        "trials": len(episodes),
        "dist_2d": float(d2.mean()),
        "dist_3d": float(d3.mean()),
    }
    for t in thresholds:
        row[f"succ_2d@{t:g}"] = float(np.mean(d2 <= t))
        row[f"succ_3d@{t:g}"] = float(np.mean(d3 <= t))
    row["fell"] = float(np.mean([e.fell for e in episodes]))
    row["standing"] = float(np.mean([e.standing for e in episodes]))
    return row


def control_table(
    episodes: Sequence[ControlEpisode], thresholds: Sequence[float] = THRESHOLDS
) -> list[dict]:
    """A row per object, then ``all``."""
    objects = sorted({e.object for e in episodes})
    rows = [
        summarize_control([e for e in episodes if e.object == o], o, thresholds) for o in objects
    ]
    return rows + [summarize_control(episodes, "all", thresholds)]


def format_control(tables: dict[str, list[dict]], threshold: float = 0.3) -> str:
    """Markdown in the paper's layout: a row per object, each method's Dist. (2-D, m) and
    Succ. (2-D, within ``threshold``) side by side."""
    methods = list(tables)
    key = f"succ_2d@{threshold:g}"
    head = "| object | " + " | ".join(f"{m} Dist. | {m} Succ." for m in methods) + " |"
    lines = [head, "|---|" + "---|---|" * len(methods)]
    groups = [r["group"] for r in next(iter(tables.values()))]
    for g in groups:
        cells = []
        for m in methods:
            row = next(r for r in tables[m] if r["group"] == g)
            cells.append(f"{row['dist_2d']:.2f} | {100 * row[key]:.1f} %")
        lines.append(f"| {g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def split_episodes(
    episodes: Sequence[ControlEpisode],
) -> tuple[list[ControlEpisode], list[ControlEpisode]]:
    """The episodes along training clips' own paths, and the others (new trajectories)."""
    training = [e for e in episodes if e.trajectory == "clip"]
    return training, [e for e in episodes if e.trajectory != "clip"]


def format_splits(episodes: dict[str, list[ControlEpisode]], threshold: float = 0.3) -> str:
    """Markdown: a row per method, its Dist. / Succ. (2-D) on the training clips' own paths,
    on the new ones (commanded, or the own paths of clips not trained on) and on all."""
    key = f"succ_2d@{threshold:g}"
    lines = [
        "| method | training paths Dist. | Succ. | new paths Dist. | Succ. | all Dist. | Succ. "
        "| trials (training / new) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for method, eps in episodes.items():
        parts = [*split_episodes(eps), list(eps)]
        cells = []
        for part in parts:
            if part:
                row = summarize_control(part, "", control_thresholds(threshold))
                cells.append(f"{row['dist_2d']:.2f} | {100 * row[key]:.1f} %")
            else:
                cells.append("- | -")
        lines.append(
            f"| {method} | " + " | ".join(cells) + f" | {len(parts[0])} / {len(parts[1])} |"
        )
    return "\n".join(lines)


def write_control(
    tables: dict[str, list[dict]],
    episodes: dict[str, list[ControlEpisode]],
    out: str | Path,
    threshold: float = 0.3,
) -> None:
    """``<out>.csv`` (a row per method and group, every column), ``<out>.json`` (rows and
    every episode) and ``<out>.md`` (the paper's layout at ``threshold``, then each method on
    the training paths and on the new ones)."""
    out = Path(out)
    key = f"succ_2d@{threshold:g}"
    short = [m for m, rows in tables.items() if any(key not in r for r in rows)]
    if short:
        raise ValueError(
            f"the table of {short[0]!r} has no success at {threshold:g} m: make it with "
            f"control_table(episodes, control_thresholds({threshold:g}))"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    columns = list(next(iter(tables.values()))[0])
    buf = [",".join(["method", *columns])]
    for method, rows in tables.items():
        for r in rows:
            buf.append(",".join([method] + [str(r[c]) for c in columns]))
    atomic_write_text(prefixed(out, ".csv"), "\n".join(buf) + "\n")
    atomic_write_json(
        prefixed(out, ".json"),
        {
            "tables": tables,
            "episodes": {m: [asdict(e) for e in eps] for m, eps in episodes.items()},
        },
    )
    text = (
        f"Final object distance to the path's end (2-D, m) and success within {threshold:g} m,"
        " per object over every path:\n\n"
        + format_control(tables, threshold)
        + "\n\nOn the training clips' own object paths and on new ones (commanded paths, and the "
        "own paths of clips not trained on):\n\n" + format_splits(episodes, threshold) + "\n"
    )
    atomic_write_text(prefixed(out, ".md"), text)
