"""Options shared by several sub-commands."""

from __future__ import annotations


def parse_env_kwargs(items: list[str]) -> dict:
    """``key:value`` pairs, each value read as YAML (never evaluated as Python)."""
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--env-kwargs: '{item}' is not KEY:VALUE")
        out[key] = yaml.safe_load(value)
    return out
