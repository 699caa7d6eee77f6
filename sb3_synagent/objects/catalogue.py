"""The procedural catalogue: the paper's 9 categories, 26 geometries, built from convex parts.

Each builder lays its parts out with the floor at z = 0; :func:`make_object` then moves the frame
origin to the centre of the bounding box, samples the surface and fixes the mass. Names are stable:
clips and configs refer to them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sb3_synagent.objects.asset import (
    DEFAULT_SURFACE_POINTS,
    ConvexPart,
    ObjectAsset,
    sample_surface,
    union_mesh,
)

CATEGORIES: tuple[str, ...] = (
    "box",
    "bucket",
    "chair",
    "clothesstand",
    "table",
    "floorlamp",
    "monitor",
    "suitcase",
    "tripod",
)


def _box(c, half) -> ConvexPart:
    return ConvexPart("box", tuple(map(float, half)), tuple(map(float, c)))  # type: ignore[arg-type]


def _cyl(c, radius, half_h, quat=(1.0, 0.0, 0.0, 0.0)) -> ConvexPart:
    return ConvexPart(
        "cylinder",
        (float(radius), float(half_h)),
        tuple(map(float, c)),  # type: ignore[arg-type]
        tuple(map(float, quat)),  # type: ignore[arg-type]
    )


def _tilted_box(a, b, half_w) -> ConvexPart:
    """A thin box from point ``a`` to point ``b`` (legs, braces)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length
    axis = np.cross([0.0, 0.0, 1.0], z)
    s = np.linalg.norm(axis)
    angle = np.arctan2(s, z[2])
    axis = axis / s if s > 1e-9 else np.array([1.0, 0.0, 0.0])
    quat = (np.cos(angle / 2), *(axis * np.sin(angle / 2)))
    return ConvexPart("box", (half_w, half_w, length / 2), tuple((a + b) / 2), tuple(quat))


def solid_box(sx: float, sy: float, sz: float) -> list[ConvexPart]:
    return [_box((0, 0, sz / 2), (sx / 2, sy / 2, sz / 2))]


def open_crate(sx: float, sy: float, sz: float, wall: float = 0.012) -> list[ConvexPart]:
    """A box open at the top (plastic crate): a floor and four walls."""
    w = wall / 2
    return [
        _box((0, 0, w), (sx / 2, sy / 2, w)),
        _box((sx / 2 - w, 0, sz / 2 + w), (w, sy / 2, sz / 2 - w)),
        _box((-sx / 2 + w, 0, sz / 2 + w), (w, sy / 2, sz / 2 - w)),
        _box((0, sy / 2 - w, sz / 2 + w), (sx / 2 - wall, w, sz / 2 - w)),
        _box((0, -sy / 2 + w, sz / 2 + w), (sx / 2 - wall, w, sz / 2 - w)),
    ]


def bucket(
    radius: float, height: float, n_staves: int = 12, wall: float = 0.012, taper: float = 0.85
) -> list[ConvexPart]:
    """An open cylinder (bucket, bin): a floor disc and ``n_staves`` wall slabs."""
    parts = [_cyl((0, 0, wall / 2), radius * taper, wall / 2)]
    r_mid = radius * (1 + taper) / 2
    chord = 2 * r_mid * np.tan(np.pi / n_staves) * 1.05
    slope = np.arctan2(radius * (1 - taper), height)
    for k in range(n_staves):
        yaw = 2 * np.pi * k / n_staves
        # rotate about z by yaw, then tilt outwards by slope about the tangent
        qz = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])
        qt = np.array([np.cos(-slope / 2), 0, np.sin(-slope / 2), 0])
        w1, x1, y1, z1 = qz
        w2, x2, y2, z2 = qt
        quat = (
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        )
        c = (r_mid * np.cos(yaw), r_mid * np.sin(yaw), wall + height / 2)
        parts.append(ConvexPart("box", (wall / 2, chord / 2, height / 2), c, quat))
    return parts


def table(
    sx: float, sy: float, sz: float, top: float = 0.03, leg: float = 0.025, inset: float = 0.05
) -> list[ConvexPart]:
    parts = [_box((0, 0, sz - top / 2), (sx / 2, sy / 2, top / 2))]
    h = (sz - top) / 2
    for x in (sx / 2 - inset, -sx / 2 + inset):
        for y in (sy / 2 - inset, -sy / 2 + inset):
            parts.append(_box((x, y, h), (leg, leg, h)))
    return parts


def round_table(radius: float, height: float) -> list[ConvexPart]:
    return [
        _cyl((0, 0, height - 0.015), radius, 0.015),
        _cyl((0, 0, height / 2), 0.03, height / 2 - 0.015),
        _cyl((0, 0, 0.015), radius * 0.55, 0.015),
    ]


def chair(seat: float, seat_h: float, back_h: float, leg: float = 0.02) -> list[ConvexPart]:
    s = seat / 2
    parts = table(seat, seat, seat_h, top=0.04, leg=leg, inset=0.03)
    parts.append(_box((-s + 0.015, 0, seat_h + back_h / 2), (0.015, s, back_h / 2)))
    return parts


def stool(radius: float, height: float) -> list[ConvexPart]:
    parts = [_cyl((0, 0, height - 0.02), radius, 0.02)]
    for k in range(4):
        yaw = np.pi / 4 + k * np.pi / 2
        top = (radius * 0.6 * np.cos(yaw), radius * 0.6 * np.sin(yaw), height - 0.04)
        foot = (radius * 1.0 * np.cos(yaw), radius * 1.0 * np.sin(yaw), 0.015)
        parts.append(_tilted_box(foot, top, 0.015))
    return parts


def office_chair(seat: float, seat_h: float, back_h: float) -> list[ConvexPart]:
    s = seat / 2
    return [
        _box((0, 0, seat_h - 0.04), (s, s, 0.04)),
        _box((-s + 0.02, 0, seat_h + back_h / 2), (0.02, s * 0.9, back_h / 2)),
        _cyl((0, 0, (seat_h - 0.08) / 2 + 0.03), 0.03, (seat_h - 0.08) / 2),
        _box((0, 0, 0.015), (0.3, 0.04, 0.015)),
        _box((0, 0, 0.015), (0.04, 0.3, 0.015)),
    ]


def clothes_stand(height: float, base_r: float, n_arms: int = 4) -> list[ConvexPart]:
    parts = [
        _cyl((0, 0, 0.02), base_r, 0.02),
        _cyl((0, 0, height / 2 + 0.02), 0.018, height / 2 - 0.02),
    ]
    for k in range(n_arms):
        yaw = 2 * np.pi * k / n_arms
        a = (0.0, 0.0, height - 0.1)
        b = (0.16 * np.cos(yaw), 0.16 * np.sin(yaw), height - 0.02)
        parts.append(_tilted_box(a, b, 0.012))
    return parts


def garment_rack(width: float, height: float, depth: float) -> list[ConvexPart]:
    w = width / 2
    return [
        _box((w - 0.02, 0, 0.015), (0.02, depth / 2, 0.015)),
        _box((-w + 0.02, 0, 0.015), (0.02, depth / 2, 0.015)),
        _box((w - 0.02, 0, height / 2), (0.015, 0.015, height / 2 - 0.03)),
        _box((-w + 0.02, 0, height / 2), (0.015, 0.015, height / 2 - 0.03)),
        _box((0, 0, height - 0.015), (w, 0.015, 0.015)),
    ]


def floor_lamp(height: float, shade_r: float, base_r: float = 0.16) -> list[ConvexPart]:
    shade_h = 0.25
    pole = height - shade_h - 0.03
    return [
        _cyl((0, 0, 0.015), base_r, 0.015),
        _cyl((0, 0, 0.03 + pole / 2), 0.015, pole / 2),
        _cyl((0, 0, height - shade_h / 2), shade_r, shade_h / 2),
    ]


def monitor(width: float, screen_h: float, stand_h: float) -> list[ConvexPart]:
    return [
        _box((0, 0, 0.01), (0.1, 0.12, 0.01)),
        _box((0, 0, 0.02 + stand_h / 2), (0.02, 0.03, stand_h / 2)),
        _box((0.03, 0, stand_h + screen_h / 2), (0.025, width / 2, screen_h / 2)),
    ]


def suitcase(sx: float, sy: float, sz: float) -> list[ConvexPart]:
    return [
        _box((0, 0, sz / 2), (sx / 2, sy / 2, sz / 2)),
        _box((0, sy / 4, sz + 0.03), (0.015, 0.01, 0.03)),
        _box((0, -sy / 4, sz + 0.03), (0.015, 0.01, 0.03)),
        _box((0, 0, sz + 0.055), (0.015, sy / 4 + 0.01, 0.008)),
    ]


def tripod(height: float, spread: float) -> list[ConvexPart]:
    hub = height - 0.15
    parts = [
        _cyl((0, 0, hub + 0.075), 0.02, 0.075),
        _box((0, 0, height + 0.02), (0.05, 0.04, 0.02)),
    ]
    for k in range(3):
        yaw = 2 * np.pi * k / 3
        foot = (spread * np.cos(yaw), spread * np.sin(yaw), 0.012)
        parts.append(_tilted_box(foot, (0.0, 0.0, hub), 0.012))
    return parts


@dataclass(frozen=True)
class CatalogueEntry:
    """A catalogue object: its category, builder and mass (kg)."""

    category: str
    build: Callable[[], list[ConvexPart]]
    mass: float


CATALOGUE: dict[str, CatalogueEntry] = {
    "box_small": CatalogueEntry("box", lambda: solid_box(0.32, 0.26, 0.22), 3.0),
    "box_medium": CatalogueEntry("box", lambda: solid_box(0.45, 0.36, 0.32), 5.0),
    "box_large": CatalogueEntry("box", lambda: solid_box(0.6, 0.45, 0.42), 8.0),
    "box_long": CatalogueEntry("box", lambda: solid_box(1.1, 0.4, 0.32), 10.0),
    "box_flat": CatalogueEntry("box", lambda: solid_box(0.55, 0.42, 0.16), 4.0),
    "plasticbox": CatalogueEntry("box", lambda: open_crate(0.55, 0.38, 0.3), 2.0),
    "bucket_small": CatalogueEntry("bucket", lambda: bucket(0.14, 0.28), 1.5),
    "bucket_large": CatalogueEntry("bucket", lambda: bucket(0.2, 0.38), 3.0),
    "trashcan": CatalogueEntry("bucket", lambda: bucket(0.19, 0.6, taper=0.9), 3.5),
    "woodchair": CatalogueEntry("chair", lambda: chair(0.44, 0.46, 0.42), 5.0),
    "stool": CatalogueEntry("chair", lambda: stool(0.17, 0.6), 3.0),
    "officechair": CatalogueEntry("chair", lambda: office_chair(0.48, 0.5, 0.5), 9.0),
    "clothesstand": CatalogueEntry("clothesstand", lambda: clothes_stand(1.7, 0.22), 4.0),
    "garmentrack": CatalogueEntry("clothesstand", lambda: garment_rack(1.0, 1.5, 0.45), 7.0),
    "table_small": CatalogueEntry("table", lambda: table(0.6, 0.6, 0.72), 8.0),
    "table_large": CatalogueEntry("table", lambda: table(1.6, 0.8, 0.75), 18.0),
    "table_coffee": CatalogueEntry("table", lambda: table(1.0, 0.55, 0.45), 9.0),
    "table_round": CatalogueEntry("table", lambda: round_table(0.45, 0.73), 10.0),
    "floorlamp": CatalogueEntry("floorlamp", lambda: floor_lamp(1.6, 0.2), 4.0),
    "floorlamp_short": CatalogueEntry("floorlamp", lambda: floor_lamp(1.2, 0.17), 3.0),
    "monitor": CatalogueEntry("monitor", lambda: monitor(0.55, 0.34, 0.12), 4.0),
    "monitor_wide": CatalogueEntry("monitor", lambda: monitor(0.8, 0.38, 0.14), 6.0),
    "suitcase": CatalogueEntry("suitcase", lambda: suitcase(0.25, 0.45, 0.65), 6.0),
    "suitcase_large": CatalogueEntry("suitcase", lambda: suitcase(0.3, 0.52, 0.78), 9.0),
    "tripod": CatalogueEntry("tripod", lambda: tripod(1.4, 0.4), 2.5),
    "tripod_small": CatalogueEntry("tripod", lambda: tripod(0.95, 0.3), 1.5),
}


def _recentre(parts: list[ConvexPart]) -> list[ConvexPart]:
    bounds = union_mesh(parts).bounds
    centre = (bounds[0] + bounds[1]) / 2
    return [
        ConvexPart(p.kind, p.size, tuple(np.asarray(p.pos) - centre), p.quat, p.vertices)
        for p in parts
    ]


def make_object(name: str, n_points: int = DEFAULT_SURFACE_POINTS, seed: int = 0) -> ObjectAsset:
    """Build the catalogue object ``name``.

    :param n_points: number of surface sample points
    :param seed: seed of the surface sampling
    """
    if name not in CATALOGUE:
        known = ", ".join(sorted(CATALOGUE))
        raise KeyError(f"unknown catalogue object '{name}'; known objects: {known}")
    entry = CATALOGUE[name]
    parts = _recentre(entry.build())
    visual = union_mesh(parts)
    points = sample_surface(visual, n_points, seed)
    return ObjectAsset(
        name, entry.category, parts, entry.mass, visual, points, {"kind": "catalogue", "name": name}
    )
