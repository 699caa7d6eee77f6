"""Resolve the object a clip names: a catalogue name or a dataset's own mesh/points entry."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sb3_synagent.objects.asset import ObjectAsset
from sb3_synagent.objects.catalogue import CATALOGUE, make_object
from sb3_synagent.objects.mesh_loader import load_mesh_object, object_from_points


def object_spec_catalogue(name: str) -> dict[str, Any]:
    """Manifest entry of a catalogue object."""
    if name not in CATALOGUE:
        raise KeyError(f"unknown catalogue object '{name}'")
    return {"kind": "catalogue", "name": name}


def resolve_object(name: str, spec: dict[str, Any] | None, root: Path | None = None) -> ObjectAsset:
    """Build the object ``name`` from its manifest ``spec`` (paths relative to ``root``).

    With no spec the name must be a catalogue object.
    """
    if spec is None or spec.get("kind") == "catalogue":
        return make_object(spec.get("name", name) if spec else name)
    root = Path(root or ".")
    kind = spec.get("kind")
    mass = spec.get("mass")
    points = None
    if spec.get("points"):
        points = np.load(root / spec["points"], allow_pickle=False)
    if kind == "mesh":
        return load_mesh_object(root / spec["path"], name=name, mass=mass, surface_points=points)
    if kind == "points":
        if points is None:
            raise ValueError(f"object '{name}': kind 'points' needs a 'points' file")
        return object_from_points(points, name, mass)
    raise ValueError(f"object '{name}': unknown kind {kind!r} (catalogue, mesh or points)")
