"""Evaluation: the paper's imitation metrics and tables, and what acts in them (trained
policies, the InterMimic-style solo-per-agent baseline, open-loop PD tracking)."""

from sb3_synagent.eval.actors import PolicyActor, ReferencePD
from sb3_synagent.eval.imitation import (
    EpisodeResult,
    evaluate,
    imitation_table,
    run_episode,
    summarize,
    write_tables,
)
from sb3_synagent.policies.frozen import ObsNormalizer

__all__ = [
    "EpisodeResult",
    "ObsNormalizer",
    "PolicyActor",
    "ReferencePD",
    "evaluate",
    "imitation_table",
    "run_episode",
    "summarize",
    "write_tables",
]
