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


def last_timesteps(path: str | Path) -> int:
    """The step count of an ``evaluations.csv``'s last row (0 when there is none)."""
    if not Path(path).exists():
        return 0
    rows, _ = read_evaluations(path)
    return int(rows[-1]["timesteps"]) if rows else 0


def plot_curves(
    runs: Mapping[str, str | Path], out: str | Path, offsets: dict[str, int] | None = None
) -> Path | None:
    """One panel per metric, a line per run, the PD-tracking bar dashed; runs without an
    ``evaluations.csv`` are left out (None when no run has one). ``offsets`` shifts a run's
    steps (a stage that continues another starts where that one ended)."""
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
            shift = (offsets or {}).get(name, 0)
            ax.plot(
                [shift + int(r["timesteps"]) for r in rows],
                [float(r[key]) for r in rows],
                color=colour,
                marker=".",
                label=name,
            )
            if base is not None:
                ax.axhline(float(base[key]), color=colour, ls="--", lw=0.8)
        ax.set_xlabel("environment steps (agent steps for two agents)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, title="dashed: open-loop PD", title_fontsize=7)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out
