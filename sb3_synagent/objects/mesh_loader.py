"""Real objects from meshes (decimated, split into convex parts, cached) or from points alone.

Convex decomposition (CoACD) of a 2,000-face mesh takes 5-15 s here, so its result is cached on
disk under the SHA-256 of the mesh file and the decomposition settings; a cache file that does
not read back is rebuilt, never trusted.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

from sb3_synagent.common.io import atomic_save_npz, file_sha256
from sb3_synagent.objects.asset import (
    DEFAULT_SURFACE_POINTS,
    ConvexPart,
    ObjectAsset,
    sample_surface,
)

log = logging.getLogger(__name__)

DEFAULT_DENSITY = 150.0  # kg/m^3 of the convex volume: furniture and boxes are mostly air
MASS_RANGE = (1.0, 25.0)


@dataclass(frozen=True)
class DecompositionSettings:
    """How a mesh becomes convex parts.

    :param max_faces: the mesh is decimated to at most this many faces first
    :param threshold: CoACD concavity threshold (lower = more, tighter parts)
    :param max_parts: upper bound on the number of convex parts
    """

    max_faces: int = 2000
    threshold: float = 0.08
    max_parts: int = 16
    seed: int = 0


def cache_dir() -> Path:
    """Where derived object data is kept (``SB3_SYNAGENT_CACHE`` overrides)."""
    root = os.environ.get("SB3_SYNAGENT_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "sb3_synagent"


def _read_mesh(path: Path) -> trimesh.Trimesh:
    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types on bad files
        raise ValueError(f"{path}: cannot read mesh ({exc})") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"{path}: no triangles in the file")
    if not np.all(np.isfinite(mesh.vertices)):
        raise ValueError(f"{path}: vertices contain NaN or Inf")
    return mesh


def decimate(mesh: trimesh.Trimesh, max_faces: int) -> trimesh.Trimesh:
    """Quadric decimation to at most ``max_faces`` faces (unchanged if already smaller)."""
    if len(mesh.faces) <= max_faces:
        return mesh
    import fast_simplification

    v, f = fast_simplification.simplify(
        np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces), target_count=max_faces
    )
    return trimesh.Trimesh(v, f, process=True)


def convex_decomposition(
    mesh: trimesh.Trimesh, settings: DecompositionSettings
) -> list[np.ndarray]:
    """Vertices of each convex part (CoACD)."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int32)),
        threshold=settings.threshold,
        max_convex_hull=settings.max_parts,
        preprocess_mode="auto",
        resolution=1000,
        mcts_iterations=60,
        mcts_max_depth=2,
        mcts_nodes=12,
        seed=settings.seed,
    )
    return [np.asarray(v, np.float64) for v, _ in parts]


def _cached_parts(
    path: Path, mesh: trimesh.Trimesh, settings: DecompositionSettings, cache: Path | None
) -> list[np.ndarray]:
    key = hashlib.sha256(
        (file_sha256(path) + json.dumps(asdict(settings), sort_keys=True)).encode()
    ).hexdigest()[:32]
    cache_file = (cache or cache_dir() / "convex") / f"{key}.npz"
    if cache_file.exists():
        try:
            with np.load(cache_file, allow_pickle=False) as z:
                counts = z["counts"]
                verts = z["vertices"]
            return np.split(verts, np.cumsum(counts)[:-1])
        except Exception as exc:
            log.warning("%s: unreadable convex cache (%s); rebuilding", cache_file, exc)
    parts = convex_decomposition(decimate(mesh, settings.max_faces), settings)
    atomic_save_npz(
        cache_file, counts=np.array([len(p) for p in parts]), vertices=np.concatenate(parts)
    )
    return parts


def _mass(parts: list[ConvexPart], mass: float | None, density: float) -> float:
    if mass is not None:
        if not (np.isfinite(mass) and mass > 0):
            raise ValueError(f"object mass must be positive, got {mass}")
        return float(mass)
    vol = sum(p.volume() for p in parts)
    return float(np.clip(vol * density, *MASS_RANGE))


def load_mesh_object(
    path: str | os.PathLike,
    name: str | None = None,
    mass: float | None = None,
    surface_points: np.ndarray | None = None,
    n_points: int = DEFAULT_SURFACE_POINTS,
    settings: DecompositionSettings | None = None,
    cache: Path | None = None,
    density: float = DEFAULT_DENSITY,
) -> ObjectAsset:
    """An object from a mesh file (OBJ, STL, PLY...) in the object's own frame, metres.

    :param surface_points: given points on the surface (e.g. a dataset's own); sampled from the
        mesh when ``None``
    :param mass: kg; from the convex volume at ``density`` (clipped to 1-25 kg) when ``None``
    """
    path = Path(path)
    settings = settings or DecompositionSettings()
    mesh = _read_mesh(path)
    parts = [ConvexPart("mesh", vertices=v) for v in _cached_parts(path, mesh, settings, cache)]
    visual = decimate(mesh, 20000)
    points = (
        np.asarray(surface_points, np.float64)
        if surface_points is not None
        else sample_surface(mesh, n_points, settings.seed)
    )
    return ObjectAsset(
        name or path.stem,
        "real",
        parts,
        _mass(parts, mass, density),
        visual,
        points,
        {"kind": "mesh", "path": str(path)},
    )


def object_from_points(
    points: np.ndarray, name: str, mass: float | None = None, density: float = DEFAULT_DENSITY
) -> ObjectAsset:
    """An object known only by surface points: one convex part, their hull."""
    points = np.asarray(points, np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
        raise ValueError(f"object '{name}': need (N>=4, 3) surface points, got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError(f"object '{name}': surface points contain NaN or Inf")
    hull = trimesh.convex.convex_hull(points)
    parts = [ConvexPart("mesh", vertices=np.asarray(hull.vertices))]
    return ObjectAsset(
        name, "real", parts, _mass(parts, mass, density), hull, points, {"kind": "points"}
    )
