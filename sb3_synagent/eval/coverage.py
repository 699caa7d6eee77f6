"""How far a scene's observations lie outside a run's observation statistics.

A policy reads its observations normalised by the statistics it was trained with. Where a
scene's inputs sit many standard deviations from them, the policy meets inputs it never
learnt to read (SB3's ``VecNormalize`` clips them at its ``clip_obs``, 10 by default), which is
why a model can act well on its own clips and no better than open-loop PD tracking on others.
Per observation term, and per body for the per-body terms, the figure is the mean over
visited states of ``(x - mean)^2 / var``: about 1 where the statistics fit the scene. The
states are those open-loop PD tracking of the reference visits from the scene's own resets.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_synagent.body.skeleton import body_names
from sb3_synagent.envs.coop_env import CoopManipulationEnv
from sb3_synagent.envs.terms.observations import OBSERVATION_TERMS
from sb3_synagent.eval.actors import ReferencePD


def visited_observations(env: CoopManipulationEnv, steps: int, seed: int = 0) -> np.ndarray:
    """``(steps * agents, D)``: every agent's observation over ``steps`` control steps of
    open-loop PD tracking, the scene reset (its own reset rules) whenever an episode ends."""
    actor = ReferencePD()
    obs, _ = env.reset(seed=seed)
    rows: list[np.ndarray] = []
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(actor(env, obs))
        rows.extend(np.asarray(obs[a], np.float64) for a in env.possible_agents)
        if any(term.values()) or any(trunc.values()):
            obs, _ = env.reset()
    return np.stack(rows)


def coverage(
    env: CoopManipulationEnv, mean: np.ndarray, var: np.ndarray, steps: int, seed: int = 0
) -> dict[str, Any]:
    """The figures of the module's text for ``env`` against statistics ``mean``, ``var``
    (a run's, possibly with extra trailing dimensions such as the slots' one-hot agent id,
    which the scene's own observation does not have)."""
    x = visited_observations(env, steps, seed)
    d = x.shape[1]
    if len(mean) < d:
        raise ValueError(
            f"the statistics have {len(mean)} observation dimensions, the scene {d}: "
            "they belong to a scene with other observation terms"
        )
    z2 = ((x - mean[:d]) ** 2 / (var[:d] + 1e-8)).mean(axis=0)
    names = body_names(env.config.hands)
    terms: dict[str, Any] = {}
    for name, (start, stop) in env.obs_layout().items():
        seg = z2[start:stop]
        row: dict[str, Any] = {
            "dims": stop - start,
            "median": float(np.median(seg)),
            "max": float(seg.max()),
        }
        per_body = OBSERVATION_TERMS[name].per_body
        if per_body and stop - start == per_body * len(names):
            by_body = seg.reshape(len(names), per_body)
            row["bodies"] = {b: float(np.median(v)) for b, v in zip(names, by_body)}
        terms[name] = row
    return {"samples": int(len(x)), "median": float(np.median(z2)), "terms": terms}


def format_coverage(report: dict[str, Any], worst_bodies: int = 4) -> str:
    """A Markdown table of :func:`coverage`'s figures, the worst bodies of each per-body term."""
    lines = [
        f"{report['samples']} observations; median over all dimensions "
        f"{report['median']:.2f} (1: the statistics fit)",
        "",
        "| term | dims | median | max | worst bodies (median) |",
        "|---|---|---|---|---|",
    ]
    for name, row in report["terms"].items():
        bodies = sorted(row.get("bodies", {}).items(), key=lambda kv: -kv[1])[:worst_bodies]
        worst = ", ".join(f"{b} {v:.1f}" for b, v in bodies)
        lines.append(
            f"| {name} | {row['dims']} | {row['median']:.2f} | {row['max']:.1f} | {worst} |"
        )
    return "\n".join(lines)
