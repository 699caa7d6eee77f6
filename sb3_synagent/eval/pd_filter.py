"""Which clips open-loop PD tracking holds: the data filter behind ``synagent data filter``.

A clip where PD tracking of the reference completes the clip leaves a policy nothing to learn;
one where the object falls within a few steps whatever acts (a retargeted grip that never
closes on it) cannot be learnt at all, and either kind only dilutes a comparison of policies.
The filter plays :class:`~sb3_synagent.eval.actors.ReferencePD` from frame 0 to the clip's
end on each clip, in the scene of its number of people (one: ``SoloImitation``, two:
``PairImitation`` with agent-agent collisions on) with the evaluation's settings, and keeps
a clip when the episode lasts at least ``min_steps`` steps and (by default) does not
complete it. It looks at nothing but the clips and PD tracking, so it can choose a benchmark
set before any policy is compared on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_synagent.envs import make_scene
from sb3_synagent.eval.actors import ReferencePD
from sb3_synagent.eval.imitation import EpisodeResult, eval_kwargs, evaluate
from sb3_synagent.motion.dataset import Dataset

#: the scene each clip is played in, by its number of people
SCENE_FOR_AGENTS = {1: "SynAgent/SoloImitation-v0", 2: "SynAgent/PairImitation-v0"}


@dataclass(frozen=True)
class PDRule:
    """Keep a clip when PD tracking's episode lasts at least ``min_steps`` steps and, with
    ``incomplete``, ends before the clip does."""

    min_steps: int
    incomplete: bool = True

    def __post_init__(self):
        if isinstance(self.min_steps, bool) or not isinstance(self.min_steps, int):
            raise TypeError(f"min_steps must be an integer, got {self.min_steps!r}")
        if self.min_steps < 1:
            raise ValueError(f"min_steps must be at least 1, got {self.min_steps}")

    def keeps(self, result: EpisodeResult) -> bool:
        return result.length >= self.min_steps and not (self.incomplete and result.success)


def pd_episodes(
    dataset: str | Path, env_kwargs: dict[str, Any] | None = None, progress: bool = False
) -> list[EpisodeResult]:
    """PD tracking's episode on every clip of ``dataset`` from frame 0, in its order;
    ``env_kwargs`` are the scene's options (e.g. ``hands``, ``action_mode``)."""
    ds = Dataset.load(dataset)
    by_agents: dict[int, list[str]] = {}
    for entry in ds.clips:
        by_agents.setdefault(entry.n_agents, []).append(entry.name)
    others = sorted(set(by_agents) - set(SCENE_FOR_AGENTS))
    if others:
        raise ValueError(
            f"{ds.root} has clips of {others[0]} people; the filter plays clips of "
            f"{' or '.join(map(str, SCENE_FOR_AGENTS))}"
        )
    results: dict[str, EpisodeResult] = {}
    for n, names in by_agents.items():
        kwargs = eval_kwargs({**(env_kwargs or {}), "dataset": str(ds.root), "clips": names})
        env = make_scene(SCENE_FOR_AGENTS[n], **kwargs)
        try:
            results.update((r.clip, r) for r in evaluate(env, ReferencePD(), names, progress))
        finally:
            env.close()
    return [results[e.name] for e in ds.clips]


def filter_record(rule: PDRule, env_kwargs: dict, results: list[EpisodeResult]) -> dict:
    """What a filtered dataset's ``created_by`` records: the rule, the scene options and each
    clip's PD episode with whether it was kept."""
    return {
        "rule": {"pd_min_steps": rule.min_steps, "incomplete": rule.incomplete},
        "env_kwargs": env_kwargs,
        "pd": {
            r.clip: {
                "length": r.length,
                "success": r.success,
                "termination": r.termination,
                "kept": rule.keeps(r),
            }
            for r in results
        },
    }
