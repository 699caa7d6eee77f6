"""One plan per stage: everything resolved and checked before the folder is claimed.

Every stage driver has the same shape: ``plan_stageN(...)`` reads and checks every input
(the configuration file and its entries, the teachers and their weights, the datasets and
the clips each phase will use, commanded paths, thresholds, the device) into one typed
:class:`StagePlan`; only then is the output folder claimed (:meth:`StagePlan.claim`,
fingerprinted by the plan's ``record``) and the plan executed. So a start that fails a check
leaves no folder behind, and a bad input of a later phase is found before the first trains.
``synagent stageN --dry-run`` prints :meth:`StagePlan.describe` and exits.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import yaml

from sb3_synagent.common.io import as_json


@dataclass(kw_only=True)
class StagePlan:
    """What a stage will do, resolved.

    :param kind: the stage's name (``stage1`` ...), the folder's kind
    :param out: the output folder
    :param record: everything that decides the results (the folder's fingerprint): a rerun
        with another record is refused
    :param owned: the names the stage writes inside ``out`` (all ``--overwrite`` removes)
    :param seed: the seed of every run
    :param device: the torch device of the policies, teachers and updates (resolved)
    :param defaults: settings added after folders were made, at the value such a folder has
    :param resolved: what else the plan decided that a reader wants to see (groups, clips,
        teachers), shown by :meth:`describe`
    """

    kind: str
    out: Path
    record: dict[str, Any]
    owned: list[str]
    seed: int = 0
    device: str = "cpu"
    defaults: dict[str, Any] | None = None
    resolved: dict[str, Any] = field(default_factory=dict)

    def describe(self) -> str:
        """The plan as YAML: the folder, the device, what it resolved and its settings."""
        shown = {
            "stage": self.kind,
            "out": str(self.out),
            "device": self.device,
            "seed": self.seed,
            "resolved": self.resolved,
            "settings": self.record,
            "writes": sorted(self.owned),
        }
        return yaml.safe_dump(as_json(shown), sort_keys=False, width=100)

    def claim(self, overwrite: bool = False) -> bool:
        """Claim ``out`` for this plan (True: it already was, with the same settings)."""
        from sb3_synagent.common.folders import claim_folder

        return claim_folder(
            self.out,
            self.kind,
            self.record,
            self.owned,
            overwrite,
            hint=f" (the same 'synagent {self.kind}' command)",
            defaults=self.defaults,
        )


P = TypeVar("P", bound=StagePlan)


def run_plan(plan: P, execute: Callable[[P, bool], Path], overwrite: bool, progress: bool) -> Path:
    """Claim the plan's folder, then execute it; returns the folder."""
    plan.claim(overwrite)
    return execute(plan, progress)
