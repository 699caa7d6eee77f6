"""The paper's imitation metrics: every clip tracked from its first frame, then a table.

Per episode: success (tracked to the clip's end without termination), length (control
steps), reward (summed over the episode, averaged over agents), and the mean body-position and
object-position errors over its steps. Per group of episodes (a subset, or all):

- Succ. Rate: successful episodes / episodes.
- Ep. Len.: mean episode length; Reward: mean episode reward.
- E_h, E_o (cm): the mean errors of the successful episodes divided by the success rate, so a
  policy that tracks well only the few clips it finishes is not rewarded for it; ``inf`` when
  nothing succeeds (the paper: "weighted by the success rate").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from sb3_synagent.common.io import atomic_write_json, atomic_write_text, prefixed
from sb3_synagent.envs.coop_env import CoopManipulationEnv

Actor = Callable[[CoopManipulationEnv, dict], dict]
COLUMNS = ("group", "episodes", "succ_rate", "ep_len", "reward", "e_h_cm", "e_o_cm")


def eval_kwargs(env_kwargs: dict) -> dict:
    """A training scene's options for evaluation: every episode from frame 0 to the clip's
    end (no reference state initialisation, no truncation)."""
    return {**env_kwargs, "random_start": False, "max_episode_steps": None}


@dataclass
class EpisodeResult:
    clip: str
    subset: str
    success: bool
    length: int
    reward: float
    body_error: float  # metres, mean over steps and agents
    object_error: float  # metres, mean over steps
    termination: str


def run_episode(
    env: CoopManipulationEnv,
    actor: Actor,
    clip: str,
    start: int = 0,
    frame_hook: Callable[[CoopManipulationEnv], None] | None = None,
) -> EpisodeResult:
    """Track ``clip`` from ``start`` until the scene ends; ``frame_hook`` sees every step."""
    obs, _ = env.reset(options={"clip": clip, "start": start})
    total, length, body, obj = 0.0, 0, [], []
    while True:
        obs, rewards, term, trunc, infos = env.step(actor(env, obs))
        length += 1
        total += float(np.mean(list(rewards.values())))
        b, o = env.tracking_errors()
        body.append(float(b.mean()))
        obj.append(o)
        if frame_hook is not None:
            frame_hook(env)
        if any(term.values()) or any(trunc.values()):
            break
    info = next(iter(infos.values()))
    entry = next(e for e in env.dataset.clips if e.name == clip)
    return EpisodeResult(
        clip,
        entry.subset,
        bool(info["success"]),
        length,
        total,
        float(np.mean(body)),
        float(np.mean(obj)),
        str(info["termination"]),
    )


def evaluate(
    env: CoopManipulationEnv,
    actor: Actor,
    clips: Iterable[str] | None = None,
    progress: bool = False,
) -> list[EpisodeResult]:
    """One episode per clip (default: all of the env's clips), each from frame 0."""
    names = list(clips or env.clip_names)
    if progress:
        from tqdm import tqdm

        names = tqdm(names, desc=f"eval {getattr(actor, 'name', '')}".strip(), unit="clip")
    return [run_episode(env, actor, n) for n in names]


def summarize(results: list[EpisodeResult], group: str = "all") -> dict:
    """One table row over ``results``."""
    if not results:
        raise ValueError(f"no episodes to summarise for '{group}'")
    ok = [r for r in results if r.success]
    rate = len(ok) / len(results)

    def weighted(values: list[float]) -> float:
        return 100.0 * float(np.mean(values)) / rate if ok else math.inf

    return {
        "group": group,
        "episodes": len(results),
        "succ_rate": rate,
        "ep_len": float(np.mean([r.length for r in results])),
        "reward": float(np.mean([r.reward for r in results])),
        "e_h_cm": weighted([r.body_error for r in ok]),
        "e_o_cm": weighted([r.object_error for r in ok]),
    }


def imitation_table(results: list[EpisodeResult]) -> list[dict]:
    """A row per subset, then ``all``."""
    subsets = sorted({r.subset for r in results})
    rows = [summarize([r for r in results if r.subset == s], s) for s in subsets]
    return rows + [summarize(results, "all")]


def format_table(tables: dict[str, list[dict]]) -> str:
    """Markdown: one block of rows per method."""
    lines = [
        "| method | group | episodes | Succ. Rate | Ep. Len. | Reward | E_h cm | E_o cm |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for method, rows in tables.items():
        for r in rows:
            lines.append(
                f"| {method} | {r['group']} | {r['episodes']} | {r['succ_rate']:.2f} | "
                f"{r['ep_len']:.1f} | {r['reward']:.1f} | {r['e_h_cm']:.2f} | "
                f"{r['e_o_cm']:.2f} |"
            )
    return "\n".join(lines)


def write_tables(
    tables: dict[str, list[dict]], episodes: dict[str, list[EpisodeResult]], out: str | Path
) -> None:
    """``<out>.csv`` (a row per method and group), ``<out>.json`` (rows and every episode)
    and ``<out>.md``."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    buf = [",".join(("method",) + COLUMNS)]
    for method, rows in tables.items():
        for r in rows:
            buf.append(",".join([method] + [str(r[c]) for c in COLUMNS]))
    atomic_write_text(prefixed(out, ".csv"), "\n".join(buf) + "\n")
    atomic_write_json(
        prefixed(out, ".json"),
        {
            "tables": {
                m: [
                    {
                        k: (None if isinstance(v, float) and math.isinf(v) else v)
                        for k, v in r.items()
                    }
                    for r in rows
                ]
                for m, rows in tables.items()
            },
            "episodes": {m: [asdict(e) for e in eps] for m, eps in episodes.items()},
            "note": "e_h_cm / e_o_cm null = inf (nothing succeeded)",
        },
    )
    atomic_write_text(prefixed(out, ".md"), format_table(tables) + "\n")
