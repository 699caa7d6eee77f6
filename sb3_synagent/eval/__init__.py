"""Evaluation: the paper's imitation and trajectory-control metrics and tables, and what acts
in them (trained policies, the InterMimic-style solo-per-agent baseline, open-loop PD
tracking, the zero-action policy)."""

from sb3_synagent.eval.actors import PolicyActor, ReferencePD, ZeroAction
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
    "ZeroAction",
    "evaluate",
    "imitation_table",
    "run_episode",
    "summarize",
    "write_tables",
]
