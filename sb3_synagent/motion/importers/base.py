"""What every importer shares: the folder loop with its report, and field checks.

A folder with some bad files imports the good ones and reports each bad one with its reason;
``strict=True`` makes the first bad file fatal.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_synagent.motion.clip import Clip, MotionFormatError, check_array

log = logging.getLogger(__name__)


class PickleNotAllowedError(PermissionError):
    """A pickle-based source was opened without the explicit opt-in."""


def require_pickle_opt_in(path: Path, allow_pickle: bool, what: str) -> None:
    """Refuse to unpickle unless the caller opted in, saying why it matters."""
    if not allow_pickle:
        raise PickleNotAllowedError(
            f"{path}: {what} files are Python pickles, and unpickling runs code from the file. "
            "Pass allow_pickle=True (CLI: --allow-pickle) only for files from a source you "
            "trust."
        )


@dataclass
class ImportReport:
    """Outcome of importing a set of files."""

    clips: list[Clip] = field(default_factory=list)
    failures: list[tuple[str, str]] = field(default_factory=list)
    #: clip name -> where its object came from (``catalogue:<name>`` or a file in the dataset)
    objects: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.failures

    def summary(self) -> str:
        lines = [f"imported {len(self.clips)} clip(s), {len(self.failures)} bad file(s)"]
        by_source: dict[str, list[str]] = {}
        for clip, source in self.objects.items():
            by_source.setdefault(source, []).append(clip)
        lines += [
            f"  object {source}: {len(names)} clip(s)"
            for source, names in sorted(by_source.items())
        ]
        lines += [f"  skipped {src}: {why}" for src, why in self.failures]
        return "\n".join(lines)


def import_many(
    sources: Iterable[Any],
    read: Callable[[Any], list[Clip]],
    strict: bool = False,
    progress: bool = False,
) -> ImportReport:
    """Apply ``read`` to each source, collecting clips and the reason for each failure."""
    report = ImportReport()
    items = list(sources)
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc="import", unit="file")
    for src in items:
        try:
            report.clips.extend(read(src))
        except PickleNotAllowedError:
            raise
        except (MotionFormatError, ValueError, KeyError, OSError, RuntimeError) as exc:
            if strict:
                raise
            log.warning("skipping %s: %s", src, exc)
            report.failures.append((str(src), str(exc)))
    return report


def field_array(source: Any, data: dict, key: str, shape: tuple, dtype=np.float64) -> np.ndarray:
    """``data[key]`` as an array of ``shape`` (None = any size), finite, or a clear error."""
    if key not in data:
        raise MotionFormatError(source, key, "missing")
    try:
        arr = np.asarray(data[key], dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise MotionFormatError(source, key, f"not numeric ({exc})") from exc
    check_array(source, key, arr, shape)
    return arr
