"""A trajectory policy's envelope: the paths it was shown to carry along, and the check that a
commanded path lies inside it.

A model card (``card.json``) may state an ``envelope``: ``max_length`` (metres walked),
``max_speed`` (m/s), ``min_radius`` (metres: the tightest turn), ``max_seconds`` (the whole
walk, its held end included), ``max_heading_deg`` (the path's first direction against the
pair's heading at the start) and ``objects``. :func:`path_measures` measures a path's
per-step targets the same ways, and :func:`outside` says, measure by measure, where a path
leaves the envelope: ``synagent play`` warns with it before carrying.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from sb3_synagent.motion.paths import start_heading


@dataclass(frozen=True)
class Envelope:
    max_length: float
    max_speed: float
    min_radius: float
    max_seconds: float
    max_heading_deg: float
    objects: tuple[str, ...] = ()

    @classmethod
    def from_card(cls, card: dict, source: str = "card.json") -> Envelope | None:
        """The card's ``envelope`` (None where it states none); a missing or unknown field is
        an error naming the card."""
        raw = card.get("envelope")
        if raw is None:
            return None
        names = {f.name for f in fields(cls)}
        unknown, missing = sorted(set(raw) - names), sorted(names - set(raw) - {"objects"})
        if unknown or missing:
            raise ValueError(
                f"{source}: field 'envelope': unknown {unknown}, missing {missing} (fields: "
                f"{', '.join(sorted(names))})"
            )
        return cls(**{**raw, "objects": tuple(raw.get("objects", ()))})


def tightest_radius(xy: np.ndarray, spacing: float = 0.1) -> float:
    """The smallest radius (m) of the circles through three successive points of the path
    ``(T, 2)`` resampled every ``spacing`` metres along it (inf for a straight path)."""
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    arc = np.r_[0.0, np.cumsum(step)]
    if arc[-1] < 2 * spacing:
        return float("inf")
    s = np.arange(0.0, arc[-1] + 1e-12, spacing)
    p = np.stack([np.interp(s, arc, xy[:, 0]), np.interp(s, arc, xy[:, 1])], 1)
    a, b, c = p[:-2], p[1:-1], p[2:]
    ab, bc, ca = (np.linalg.norm(u, axis=1) for u in (b - a, c - b, a - c))
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore"):
        radii = np.where(cross > 1e-12, ab * bc * ca / (2 * cross), np.inf)
    return float(radii.min()) if len(radii) else float("inf")


def path_measures(targets: np.ndarray, dt: float, clip_path: np.ndarray) -> dict[str, float]:
    """A path's per-step targets ``(T, 3)`` measured as an :class:`Envelope` states them;
    ``clip_path``: the clip's own object path, whose start gives the pair's heading."""
    xy = np.asarray(targets, np.float64)[:, :2]
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    measures = {
        "length": float(step.sum()),
        "speed": float(step.max() / dt) if len(step) else 0.0,
        "radius": tightest_radius(xy),
        "seconds": float((len(xy) - 1) * dt),
        "heading_deg": 0.0,
    }
    try:  # the path's first direction, by the rule that gives the pair's heading
        off = start_heading(targets) - start_heading(clip_path)
    except ValueError:  # a path that never leaves its start has no direction to be off
        return measures
    measures["heading_deg"] = float(abs(np.degrees(np.angle(np.exp(1j * off)))))
    return measures


def outside(envelope: Envelope, measures: dict[str, float], object_name: str) -> list[str]:
    """Where a path leaves the envelope, one phrase a measure (empty: inside)."""
    e, m = envelope, measures
    tol = 1e-6  # a path walked exactly to a limit is inside it (float rounding)
    out = []
    if m["length"] > e.max_length + tol:
        out.append(f"{m['length']:.2f} m long (at most {e.max_length:g} m)")
    if m["speed"] > e.max_speed + tol:
        out.append(f"walked at up to {m['speed']:.2f} m/s (at most {e.max_speed:g} m/s)")
    if m["radius"] < e.min_radius - tol:
        out.append(f"turns on a {m['radius']:.2f} m radius (at least {e.min_radius:g} m)")
    if m["seconds"] > e.max_seconds + tol:
        out.append(f"{m['seconds']:.1f} s with its hold (at most {e.max_seconds:g} s)")
    if m["heading_deg"] > e.max_heading_deg + tol:
        out.append(
            f"starts {m['heading_deg']:.0f} degrees off the pair's heading (at most "
            f"{e.max_heading_deg:g})"
        )
    if e.objects and object_name not in e.objects:
        out.append(f"carries {object_name} (trained on {', '.join(e.objects)})")
    return out
