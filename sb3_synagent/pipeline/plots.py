"""Learning curves of a stage: the evaluations from frame 0 against the PD-tracking bar."""

from __future__ import annotations

import csv
from collections.abc import Mapping
from pathlib import Path

PANELS = (
    ("reward", "episode return"),
    ("ep_len", "episode length (steps)"),
    ("succ_rate", "clip completion rate"),
)


def read_evaluations(path: str | Path) -> tuple[list[dict], dict | None]:
    """Rows of an ``evaluations.csv`` (policy rows, baseline row)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    baseline = next((r for r in rows if r["actor"] == "reference_pd"), None)
    return [r for r in rows if r["actor"] == "policy"], baseline


def steps_of(rows: list[dict], shift: int = 0, scale: int = 1) -> list[int]:
    """The x values of evaluation ``rows``: ``shift + scale * timesteps``."""
    return [shift + scale * int(r["timesteps"]) for r in rows]


def last_timesteps(path: str | Path) -> int:
    """The step count of an ``evaluations.csv``'s last row (0 when there is none)."""
    if not Path(path).exists():
        return 0
    rows, _ = read_evaluations(path)
    return int(rows[-1]["timesteps"]) if rows else 0


def plot_curves(
    runs: Mapping[str, str | Path],
    out: str | Path,
    offsets: dict[str, int] | None = None,
    scales: dict[str, int] | None = None,
    xlabel: str = "environment steps (agent steps for two agents)",
) -> Path | None:
    """One panel per metric, a line per run, the PD-tracking bar dashed; runs without an
    ``evaluations.csv`` are left out (None when no run has one). ``offsets`` shifts a run's
    steps (a stage that continues another starts where that one ended); ``scales`` multiplies
    them (a centralised run's steps act every agent: x2 on the agent-step axis of the
    shared-weight runs)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    present = {k: Path(p) for k, p in runs.items() if Path(p).exists()}
    if not present:
        return None
    fig, axes = plt.subplots(1, len(PANELS), figsize=(5 * len(PANELS), 3.6))
    for (key, label), ax in zip(PANELS, axes):
        for i, (name, path) in enumerate(present.items()):
            rows, base = read_evaluations(path)
            colour = f"C{i}"
            shift, scale = (offsets or {}).get(name, 0), (scales or {}).get(name, 1)
            ax.plot(
                steps_of(rows, shift, scale),
                [float(r[key]) for r in rows],
                color=colour,
                marker=".",
                label=name,
            )
            if base is not None:
                ax.axhline(float(base[key]), color=colour, ls="--", lw=0.8)
        ax.set_xlabel(xlabel)
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, title="dashed: open-loop PD", title_fontsize=7)
    return _save(fig, out)


def plot_control(episodes: Mapping[str, list], out: str | Path, threshold: float = 0.3) -> Path:
    """The control table as a picture: per method, the mean final 2-D distance on the clips'
    own paths and on the commanded ones (bars), the success within ``threshold`` written at
    each bar's end and the threshold dashed. ``episodes``: method -> its
    :class:`~sb3_synagent.eval.control.ControlEpisode` s."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from sb3_synagent.eval.control import split_episodes

    methods = list(episodes)
    fig, ax = plt.subplots(figsize=(7.5, 0.55 * len(methods) + 1.4))
    height = 0.38
    for i, method in enumerate(methods):
        parts = zip(("training paths", "new paths"), split_episodes(episodes[method]))
        for j, (label, eps) in enumerate(parts):
            if not eps:
                continue
            d = np.array([e.final_dist_2d for e in eps])
            y = i + (j - 0.5) * height
            ax.barh(y, d.mean(), height, color=f"C{j}", label=label if i == 0 else None)
            ax.text(
                d.mean(),
                y,
                f" {100 * np.mean(d <= threshold):.0f} % ({len(eps)})",
                va="center",
                fontsize=7,
            )
    ax.axvline(threshold, color="k", ls="--", lw=0.8)
    ax.set_xlim(0, 1.3 * max(ax.get_xlim()[1], threshold))
    ax.set_yticks(range(len(methods)), methods, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel(
        f"mean final 2-D distance to the path's end (m); at each bar: success within "
        f"{threshold:g} m (trials)",
        fontsize=8,
    )
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)
    ax.grid(axis="x", alpha=0.3)
    return _save(fig, out)


def _save(fig, out: str | Path) -> Path:
    """Write ``fig`` to ``out`` atomically (a hidden temporary file renamed into place)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out
