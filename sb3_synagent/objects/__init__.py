"""Objects: the procedural catalogue, real meshes (decimated, convex-decomposed, cached)."""

from sb3_synagent.objects.asset import ConvexPart, ObjectAsset, object_model_xml
from sb3_synagent.objects.catalogue import CATALOGUE, CATEGORIES, make_object
from sb3_synagent.objects.mesh_loader import load_mesh_object, object_from_points
from sb3_synagent.objects.registry import resolve_object

__all__ = [
    "CATALOGUE",
    "CATEGORIES",
    "ConvexPart",
    "ObjectAsset",
    "load_mesh_object",
    "make_object",
    "object_from_points",
    "object_model_xml",
    "resolve_object",
]
