"""Shared fixtures: the real data in ../shared (skipped when absent) and small generated data."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede importing mujoco

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
OMOMO = SHARED / "omomo_intermimic"
REF_HUMANOID = SHARED / "intermimic_humanoid" / "omomo.xml"
#: where the warp backend's tests run: Warp's CPU device, or the GPU ``make bench-gpu`` names
WARP_DEVICE = os.environ.get("SB3_SYNAGENT_WARP_DEVICE", "cpu")


def need_shared(path: Path) -> Path:
    """Skip the calling test unless ``path`` (under ../shared/data) exists."""
    if not path.exists():
        pytest.skip(
            f"real data not found at {path} (tests that use ../shared/data skip without it)"
        )
    return path


@pytest.fixture(autouse=True, scope="session")
def _isolated_cache(tmp_path_factory):
    """Derived-object caches go to a temporary folder, never the user's home; so do the
    default logs of SB3 models made without a run folder (SB3 writes them to $SB3_LOGDIR)."""
    os.environ["SB3_SYNAGENT_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    os.environ["SB3_LOGDIR"] = str(tmp_path_factory.mktemp("sb3_logs"))
    yield


@pytest.fixture(scope="session")
def synth_dataset(tmp_path_factory):
    """A small synthetic dataset: two subjects x 2 solo clips + 1 pair clip."""
    from sb3_synagent.motion.synthetic import synthesize

    out = tmp_path_factory.mktemp("synth") / "ds"
    return synthesize(
        out, seed=3, subjects=["subj_tall", "subj_stocky"], solo_per_subject=2, pairs=1
    )


@pytest.fixture(scope="session")
def agent_dataset(tmp_path_factory):
    """Synthetic clips made for the simulated agent's own (template) body: 2 solo + 1 pair."""
    from sb3_synagent.motion.synthetic import synthesize

    out = tmp_path_factory.mktemp("agent") / "ds"
    return synthesize(out, seed=1, subjects=["agent"], solo_per_subject=2, pairs=1)


@pytest.fixture(scope="session")
def real_dataset(tmp_path_factory):
    """Three real OMOMO clips imported from ../shared (skipped when absent)."""
    from sb3_synagent.motion.importers import import_intermimic

    clips = need_shared(OMOMO / "clips")
    src = tmp_path_factory.mktemp("real_src")
    for name in ("sub8_largebox_000.pt", "sub8_plasticbox_001.pt", "sub2_woodchair_003.pt"):
        (src / name).symlink_to(clips / name)
    out = tmp_path_factory.mktemp("real") / "ds"
    report = import_intermimic(src, out, OMOMO / "objects")
    assert report.ok
    from sb3_synagent.motion import Dataset

    return Dataset.load(out)
