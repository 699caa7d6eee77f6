"""Output folders that know what they own and what settings made them.

A command that writes a folder of results claims it with :func:`claim_folder`: a marker file
records the kind of folder, a fingerprint of its resolved settings and the names it owns. A
rerun with the same settings continues (resumes); with other settings it is refused with the
difference shown, unless ``overwrite`` is given, which removes only the names the folder owns
(never anything else a user keeps there). A non-empty folder without a marker is never
written into.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from sb3_synagent.common.io import as_json, atomic_write_json

MARKER = "synagent_folder.json"


class FolderSettingsError(ValueError):
    """A rerun into a folder made with other settings (the message shows the difference)."""


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix.rstrip("."): value}


def settings_diff(old: dict, new: dict, limit: int = 8) -> list[str]:
    """``field: old -> new`` lines of two nested settings mappings (at most ``limit``)."""
    a, b = _flatten(as_json(old)), _flatten(as_json(new))
    keys = sorted(k for k in set(a) | set(b) if a.get(k, "<unset>") != b.get(k, "<unset>"))
    lines = [f"{k}: {a.get(k, '<unset>')!r} -> {b.get(k, '<unset>')!r}" for k in keys[:limit]]
    if len(keys) > limit:
        lines.append(f"... and {len(keys) - limit} more")
    return lines


def _same_but_added(old: dict, new: dict, defaults: dict[str, Any]) -> bool:
    """Whether ``old`` and ``new`` differ only in settings ``old`` lacks, each at its
    ``defaults`` value in ``new``."""
    a, b = _flatten(old), _flatten(as_json(new))
    added = {k for k in set(b) - set(a) if k in defaults}
    return (
        bool(added)
        and all(b[k] == as_json(defaults[k]) for k in added)
        and ({k: v for k, v in b.items() if k not in added} == a)
    )


def _remove(folder: Path, names: Iterable[str]) -> None:
    for name in names:
        path = folder / name
        if path.parent != folder:  # a marker naming something outside: never follow it
            continue
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()


def claim_folder(
    folder: str | Path,
    kind: str,
    settings: dict[str, Any],
    owned: Iterable[str],
    overwrite: bool = False,
    hint: str = "",
    defaults: dict[str, Any] | None = None,
) -> bool:
    """Make ``folder`` this command's, for these ``settings``; returns True when it already
    was (same kind, same settings: continue where it stopped).

    :param owned: names inside the folder this command writes (removed by ``overwrite``)
    :param hint: how to rerun (added to the refusal)
    :param defaults: dotted setting -> the value a folder made before that setting existed
        was made with (a setting added later whose default keeps the old behaviour): such a
        folder continues when the setting is at that value, and its marker is brought up to date
    """
    folder = Path(folder)
    owned = sorted(set(owned) | {MARKER})
    marker = folder / MARKER
    settings = as_json(settings)  # what the marker will read back
    if marker.exists():
        old = json.loads(marker.read_text())
        if old.get("kind") != kind:
            raise FileExistsError(
                f"{folder} holds a '{old.get('kind')}' folder, not a "
                f"'{kind}' one; choose another folder"
            )
        if old.get("settings") == settings:
            return True
        if _same_but_added(old.get("settings", {}), settings, defaults or {}):
            atomic_write_json(marker, {**old, "settings": settings})
            return True
        if not overwrite:
            diff = "\n  ".join(settings_diff(old.get("settings", {}), settings))
            raise FolderSettingsError(
                f"{folder} was made with other settings; rerun with the same ones to continue "
                f"it, choose another folder, or pass --overwrite to start it again (only its "
                f"own files are removed){hint}. Differences (folder -> now):\n  {diff}"
            )
        _remove(folder, set(old.get("owned", [])) | set(owned))
    elif folder.exists() and any(folder.iterdir()):
        raise FileExistsError(
            f"{folder} is not empty and was not made by this command; "
            "choose a new or empty folder (nothing in it is touched)"
        )
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_json(marker, {"kind": kind, "settings": settings, "owned": owned})
    return False
