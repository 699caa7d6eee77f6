"""An object ready for physics: convex collision parts, a visual mesh, surface points, a mass.

The object's frame is the frame its motion data is given in (for catalogue objects: the centre of
the bounding box, z up). Collision parts are convex, as MuJoCo needs: primitives (box, cylinder)
where the geometry allows, convex meshes otherwise.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
import trimesh

DEFAULT_SURFACE_POINTS = 1024


@dataclass(frozen=True)
class ConvexPart:
    """One convex collision piece in the object frame.

    :param kind: ``box`` (``size`` = half extents), ``cylinder`` (``size`` = radius, half
        height; axis = local z) or ``mesh`` (``vertices`` of a convex hull)
    :param pos: centre of the primitive
    :param quat: orientation of the primitive, ``w x y z``
    """

    kind: str
    size: tuple[float, ...] = ()
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    vertices: np.ndarray | None = None

    def mesh(self) -> trimesh.Trimesh:
        """This part as a triangle mesh in the object frame."""
        if self.kind == "mesh":
            assert self.vertices is not None
            return trimesh.convex.convex_hull(self.vertices)
        tf = trimesh.transformations.quaternion_matrix(self.quat)
        tf[:3, 3] = self.pos
        if self.kind == "box":
            return trimesh.creation.box(extents=2 * np.asarray(self.size), transform=tf)
        if self.kind == "cylinder":
            return trimesh.creation.cylinder(
                radius=self.size[0], height=2 * self.size[1], sections=24, transform=tf
            )
        raise ValueError(f"unknown part kind {self.kind!r}")

    def volume(self) -> float:
        if self.kind == "box":
            return float(8 * np.prod(self.size))
        if self.kind == "cylinder":
            return float(np.pi * self.size[0] ** 2 * 2 * self.size[1])
        return float(abs(self.mesh().volume))


@dataclass
class ObjectAsset:
    """A manipulable object.

    :param name: stable name (the key clips refer to)
    :param category: one of the paper's 9 categories, or ``"real"`` for imported meshes
    :param parts: convex collision parts
    :param mass: total mass, kg, spread over the parts by volume
    :param visual: mesh for rendering and surface queries, object frame
    :param surface_points: ``(N, 3)`` points on the surface, object frame
    """

    name: str
    category: str
    parts: list[ConvexPart]
    mass: float
    visual: trimesh.Trimesh
    surface_points: np.ndarray
    source: dict = field(default_factory=dict)

    @property
    def bounds(self) -> np.ndarray:
        """``(2, 3)`` axis-aligned bounds of the visual mesh in the object frame."""
        return np.asarray(self.visual.bounds)

    @property
    def rest_height(self) -> float:
        """Height of the frame origin when the object stands upright on the floor."""
        return float(-self.bounds[0, 2])

    def mjcf_body(
        self,
        prefix: str = "obj",
        contype: int = 1,
        conaffinity: int = 1,
        rgba=(0.85, 0.55, 0.3, 1.0),
    ) -> tuple[ET.Element, list[ET.Element]]:
        """The object as a free MuJoCo body plus the ``<mesh>`` assets it needs."""
        body = ET.Element("body", {"name": prefix, "pos": f"0 0 {self.rest_height:.6g}"})
        ET.SubElement(body, "freejoint", {"name": prefix})
        assets: list[ET.Element] = []
        volumes = np.array([max(p.volume(), 1e-9) for p in self.parts])
        masses = self.mass * volumes / volumes.sum()
        for i, (part, m) in enumerate(zip(self.parts, masses)):
            attrs = {
                "name": f"{prefix}_part{i}",
                "mass": f"{m:.6g}",
                "contype": str(contype),
                "conaffinity": str(conaffinity),
                "rgba": " ".join(map(str, rgba)),
                "condim": "3",
                "friction": "1.0 0.02 0.01",
            }
            if part.kind == "mesh":
                mesh_name = f"{prefix}_mesh{i}"
                verts = np.asarray(part.vertices)
                assets.append(
                    ET.Element(
                        "mesh",
                        {
                            "name": mesh_name,
                            "vertex": " ".join(f"{v:.6g}" for v in verts.reshape(-1)),
                        },
                    )
                )
                attrs.update({"type": "mesh", "mesh": mesh_name})
            else:
                attrs.update(
                    {
                        "type": part.kind,
                        "size": " ".join(f"{s:.6g}" for s in part.size),
                        "pos": " ".join(f"{s:.6g}" for s in part.pos),
                        "quat": " ".join(f"{s:.6g}" for s in part.quat),
                    }
                )
            ET.SubElement(body, "geom", attrs)
        return body, assets


def sample_surface(
    mesh: trimesh.Trimesh, count: int = DEFAULT_SURFACE_POINTS, seed: int = 0
) -> np.ndarray:
    """``(count, 3)`` area-uniform points on a mesh, deterministic by ``seed``."""
    points, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.asarray(points, dtype=np.float64)


def union_mesh(parts: list[ConvexPart]) -> trimesh.Trimesh:
    """The parts' meshes concatenated (overlaps kept: good enough for drawing and sampling)."""
    return trimesh.util.concatenate([p.mesh() for p in parts])  # type: ignore[return-value]


def object_model_xml(asset: ObjectAsset, timestep: float = 1.0 / 90.0) -> str:
    """A complete model with the object on a floor (compile-and-step tests, previews)."""
    root = ET.Element("mujoco", {"model": f"object_{asset.name}"})
    ET.SubElement(root, "option", {"timestep": f"{timestep:.6g}", "integrator": "implicitfast"})
    body, meshes = asset.mjcf_body()
    if meshes:
        ET.SubElement(root, "asset").extend(meshes)
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "geom", {"name": "floor", "type": "plane", "size": "20 20 0.1"})
    world.append(body)
    return ET.tostring(root, encoding="unicode")
