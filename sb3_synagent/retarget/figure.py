"""One frame of source, direct transfer and retargeted motion side by side (a PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sb3_synagent.body.skeleton import HAND_BODIES, parent_indices
from sb3_synagent.common.rotations import quat_to_matrix
from sb3_synagent.motion.clip import Clip


def contact_frame(clip: Clip) -> int:
    """The frame with the most wrists labelled +1 (the middle one among ties)."""
    counts = np.sum(
        [(a.contact[:, [a.body_index(h) for h in HAND_BODIES]] == 1).sum(1) for a in clip.agents],
        axis=0,
    )
    best = np.flatnonzero(counts == counts.max())
    return int(best[len(best) // 2])


def compare_figure(
    path: str | Path,
    clips: list[tuple[str, Clip]],
    surface_points: np.ndarray,
    frame: int | None = None,
) -> Path:
    """Write a PNG with one 3-D panel per ``(title, clip)`` at ``frame`` (default: the
    source's frame with the most hand contacts)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = contact_frame(clips[0][1]) if frame is None else frame
    fig = plt.figure(figsize=(5 * len(clips), 5))
    first = clips[0][1]
    obj = (quat_to_matrix(first.object_quat[frame]) @ surface_points.T).T + first.object_pos[frame]
    centre = obj.mean(0)
    for k, (title, clip) in enumerate(clips):
        ax = fig.add_subplot(1, len(clips), k + 1, projection="3d")
        ax.scatter(*obj.T, s=2, c="tab:orange", alpha=0.5)
        for a, colour in zip(clip.agents, ("tab:blue", "tab:green", "tab:purple")):
            pos = a.body_pos[frame]
            for i, p in enumerate(parent_indices(a.body_names)):
                if p >= 0:
                    ax.plot(*np.stack([pos[p], pos[i]]).T, c=colour, lw=1.5)
            hands = pos[[a.body_index(h) for h in HAND_BODIES]]
            ax.scatter(*hands.T, s=25, c="k")
        ax.set_title(f"{title} (frame {frame})")
        ax.set_xlim(centre[0] - 1, centre[0] + 1)
        ax.set_ylim(centre[1] - 1, centre[1] + 1)
        ax.set_zlim(0, 2)
        ax.view_init(elev=15, azim=-60)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=90, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)
    return path
