"""What made an artefact: package version, git revision, command line, time."""

from __future__ import annotations

import datetime as _dt
import functools
import subprocess
import sys
from pathlib import Path

from sb3_synagent import __version__


@functools.cache
def git_revision() -> str | None:
    """The package checkout's git revision (with ``+dirty`` for local changes), if any: read
    once per process, so a long run records the code it started with even when the checkout
    moves on meanwhile (``synagent`` reads it as it starts)."""
    root = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return rev + ("+dirty" if dirty else "")


def provenance(**extra) -> dict:
    """A JSON-ready record of how something was made, plus ``extra`` fields (seed, config)."""
    return {
        "package": "sb3-synagent",
        "version": __version__,
        "git_revision": git_revision(),
        "command": list(sys.argv),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        **extra,
    }
