"""Shared fixtures: the real data in ../shared (skipped when absent) and small generated data."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
OMOMO = SHARED / "omomo_intermimic"
REF_HUMANOID = SHARED / "intermimic_humanoid" / "omomo.xml"


def need_shared(path: Path) -> Path:
    """Skip the calling test unless ``path`` (under ../shared/data) exists."""
    if not path.exists():
        pytest.skip(f"real data not found at {path} (tests that use ../shared/data skip "
                    "without it)")
    return path


@pytest.fixture(autouse=True, scope="session")
def _isolated_cache(tmp_path_factory):
    """Derived-object caches go to a temporary folder, never the user's home."""
    os.environ["SB3_SYNAGENT_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield


@pytest.fixture(scope="session")
def synth_dataset(tmp_path_factory):
    """A small synthetic dataset: two subjects x 2 solo clips + 1 pair clip."""
    from sb3_synagent.motion.synthetic import synthesize

    out = tmp_path_factory.mktemp("synth") / "ds"
    return synthesize(out, seed=3, subjects=["subj_tall", "subj_stocky"], solo_per_subject=2,
                      pairs=1)
