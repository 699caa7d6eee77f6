"""The steering evaluation: commanded paths relative to the pair's heading, from rest, their
end held, and the table per kind of path.

:data:`HELDOUT_PATHS` is the held-out set of the steering issue: lines of 1.0 and 1.5 m at
-45, -20, 0, +20 and +45 degrees to the pair's heading, and a 2 m line followed by a
90-degree turn (radius 1 m, then 1 m on) left and right, each an ``ahead:`` path
(:mod:`~sb3_synagent.motion.paths`) walked from the object's start. :func:`kind_rows`
tables episodes (:class:`~sb3_synagent.eval.control.ControlEpisode`) per kind (the path
name's part before ``_``): trials, the share ending within the threshold (2-D), the mean
final distance, the share that fell, the share standing at the end, and of the arrivals
(within the threshold) the share that did not fall and stands: held the end without falling;
the last row, ``commanded``, is every commanded path together (the held-out trials).
:func:`start_rows` tables the commanded paths per start, with the fewest and most steps its
episodes lasted: a start whose every episode ends within a few steps loses the object at once,
whatever it is told.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sb3_synagent.eval.control import ControlEpisode


def _line(length: float, degrees: float) -> str:
    a = np.radians(degrees)
    return f"ahead:line:{length * np.cos(a):.6g},{length * np.sin(a):.6g}"


HELDOUT_PATHS: dict[str, str] = {
    **{
        f"line{length:.1f}_{deg:+03d}": _line(length, deg)
        for length in (1.0, 1.5)
        for deg in (-45, -20, 0, 20, 45)
    },
    "turn_left": "ahead:route:2,90,1,1",
    "turn_right": "ahead:route:2,-90,1,1",
}
PATH_SETS: dict[str, dict[str, str]] = {"heldout": HELDOUT_PATHS}


def path_kind(name: str) -> str:
    """A commanded path's kind: its name up to the first ``_`` (``line1.0_+20`` ->
    ``line1.0``; the clip's own paths keep theirs)."""
    return name.split("_", 1)[0]


OWN = ("clip", "new clip")  # the trajectories of the clips' own paths: not commanded


def kind_rows(episodes: Sequence[ControlEpisode], threshold: float = 0.3) -> list[dict]:
    """A row per path kind (in first-seen order), then ``commanded``: every commanded path
    together (the clips' own paths, kinds ``clip`` and ``new clip``, left out)."""
    kinds: dict[str, list[ControlEpisode]] = {}
    for e in episodes:
        kinds.setdefault(path_kind(e.trajectory), []).append(e)
    rows = [_row(k, eps, threshold) for k, eps in kinds.items()]
    commanded = [e for e in episodes if e.trajectory not in OWN]
    return rows + [_row("commanded", commanded, threshold)] if commanded else rows


def start_rows(episodes: Sequence[ControlEpisode], threshold: float = 0.3) -> list[dict]:
    """A row per start (clip, in first-seen order) over its commanded paths, with the steps
    its episodes lasted: whether a start is lost at once (the object out of the hands in the
    first steps) or late."""
    starts: dict[str, list[ControlEpisode]] = {}
    for e in episodes:
        if e.trajectory not in OWN:
            starts.setdefault(e.clip, []).append(e)
    return [_row(c, eps, threshold) for c, eps in starts.items()]


def _row(kind: str, eps: list[ControlEpisode], threshold: float) -> dict:
    arrived = [e for e in eps if e.final_dist_2d <= threshold]
    held = [e for e in arrived if e.standing and not e.fell]
    return {
        "kind": kind,
        "trials": len(eps),
        "within": len(arrived) / len(eps),
        "dist_2d": float(np.mean([e.final_dist_2d for e in eps])),
        "fell": float(np.mean([e.fell for e in eps])),
        "standing": float(np.mean([e.standing for e in eps])),
        "arrived": len(arrived),
        "held": len(held) / len(arrived) if arrived else float("nan"),
        "steps": (min(e.steps for e in eps), max(e.steps for e in eps)),
    }


def format_kinds(
    tables: dict[str, list[dict]], threshold: float = 0.3, column: str = "path kind"
) -> str:
    """Markdown: per method and path kind (or start: ``column`` names it), trials, within
    ``threshold``, mean final distance, falls, standing at the end, of the arrivals the share
    that held the end standing, and the fewest and most steps an episode lasted."""
    lines = [
        f"| method | {column} | trials | within {threshold:g} m | mean final dist. (m) | fell "
        "| standing at the end | arrivals held standing | steps |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for method, rows in tables.items():
        for r in rows:
            held = "-" if not r["arrived"] else f"{100 * r['held']:.0f} % of {r['arrived']}"
            lines.append(
                f"| {method} | {r['kind']} | {r['trials']} | {100 * r['within']:.0f} % | "
                f"{r['dist_2d']:.2f} | {100 * r['fell']:.0f} % | {100 * r['standing']:.0f} % "
                f"| {held} | {r['steps'][0]}-{r['steps'][1]} |"
            )
    return "\n".join(lines) + "\n"
