"""Atomic file writes: a crash mid-write never leaves a half-written file behind."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np


def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: read once: ``os.umask`` can only be read by setting it, which is not thread-safe
_UMASK = _current_umask()
FILE_MODE = 0o666 & ~_UMASK
DIR_MODE = 0o777 & ~_UMASK


def _atomic_target(path: Path) -> tuple[int, str]:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.fchmod(fd, FILE_MODE)  # mkstemp makes 0600; a plain open() would honour the umask
    return fd, tmp


def temporary_dir(parent: str | os.PathLike, name: str) -> Path:
    """A new empty folder in ``parent`` (``.<name>.<random>.tmp``, the user's umask), to be
    filled and renamed into place."""
    Path(parent).mkdir(parents=True, exist_ok=True)
    path = Path(tempfile.mkdtemp(dir=parent, prefix=f".{name}.", suffix=".tmp"))
    os.chmod(path, DIR_MODE)
    return path


def remove_stale_temporaries(folder: str | os.PathLike) -> list[Path]:
    """Remove the ``.<name>.<random>.tmp`` files and folders a killed write left in
    ``folder`` (only those: names we make); returns what was removed."""
    import shutil

    removed: list[Path] = []
    folder = Path(folder)
    if not folder.is_dir():
        return removed
    for p in folder.glob(".*.tmp"):
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
        removed.append(p)
    return removed


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``."""
    path = Path(path)
    fd, tmp = _atomic_target(path)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write UTF-8 text atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def json_default(obj: Any) -> Any:
    """JSON's fallback: a checked config's nested dataclass (say ``env_kwargs.termination``)
    as the mapping it was given as; anything else is an error naming its type."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serializable")


def as_json(obj: Any) -> Any:
    """``obj`` as it reads back from JSON (nested dataclasses as mappings, tuples as lists)."""
    return json.loads(json.dumps(obj, default=json_default))


def atomic_write_json(path: str | os.PathLike, obj: Any) -> None:
    """Write JSON (indented, keys in insertion order) atomically; nested dataclasses are
    written as mappings."""
    atomic_write_text(path, json.dumps(obj, indent=2, default=json_default) + "\n")


def atomic_save_npz(path: str | os.PathLike, **arrays: np.ndarray) -> None:
    """Save arrays as a compressed ``.npz`` atomically (object arrays are refused)."""
    path = Path(path)
    for key, arr in arrays.items():
        if np.asarray(arr).dtype == object:
            raise TypeError(f"{path}: field '{key}' is an object array; refusing to pickle it")
    fd, tmp = _atomic_target(path)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, **arrays)  # type: ignore[arg-type]
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def file_sha256(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's bytes (cache keys for derived assets)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def prefixed(prefix: str | os.PathLike, ext: str) -> Path:
    """The file ``<prefix><ext>`` of a table-files prefix: the extension is appended, never
    put in place of a dot the prefix has (``wp_three.csv`` -> ``wp_three.csv.md``), so every
    file of one prefix follows one rule."""
    return Path(f"{os.fspath(prefix)}{ext}")
