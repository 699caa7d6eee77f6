"""Dataset folders: nothing a user owns is lost, nothing half-written is left behind."""

from __future__ import annotations

import json

import pytest

from sb3_synagent.cli.main import main
from sb3_synagent.motion.dataset import MANIFEST, Dataset
from sb3_synagent.motion.synthetic import synthesize

SMALL = dict(subjects=["agent"], solo_objects=["suitcase"], solo_per_subject=1, pairs=0)
SYNTH = [
    "data",
    "synth",
    "--subjects",
    "agent",
    "--objects",
    "suitcase",
    "--solo-per-subject",
    "1",
    "--pairs",
    "0",
]


def test_overwrite_replaces_only_the_datasets_own_files(tmp_path):
    proj = tmp_path / "proj"
    (proj / "src").mkdir(parents=True)
    (proj / "src" / "train.py").write_text("x")
    # a folder that holds no dataset of ours is never written into, with or without --overwrite
    for extra in ([], ["--overwrite"]):
        assert main([*SYNTH, "--out", str(proj), *extra]) == 2
    assert sorted(p.name for p in proj.iterdir()) == ["src"]
    ds = tmp_path / "ds"
    assert main([*SYNTH, "--out", str(ds)]) == 0
    (ds / "notes.md").write_text("mine")
    (ds / "clips" / "mine.txt").write_text("mine")  # inside a folder the dataset owns
    assert main([*SYNTH, "--out", str(ds)]) == 2  # an existing dataset needs --overwrite
    assert main([*SYNTH, "--out", str(ds), "--overwrite", "--seed", "5"]) == 0
    assert (ds / "notes.md").read_text() == "mine"
    assert json.loads((ds / MANIFEST).read_text())["created_by"]["seed"] == 5
    assert not (ds / "clips" / "mine.txt").exists()  # clips/ is the dataset's, replaced whole
    assert not list(tmp_path.glob(".*.tmp")) and not list(ds.glob(".*.tmp"))


def test_ctrl_c_during_synth_leaves_nothing_half_made(tmp_path, monkeypatch):
    import sb3_synagent.motion.synthetic as synth

    real = synth.make_clip
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(synth, "make_clip", interrupted)
    out = tmp_path / "ds"
    with pytest.raises(KeyboardInterrupt):
        synthesize(out, **{**SMALL, "solo_objects": ["suitcase", "monitor"], "solo_per_subject": 2})
    assert not out.exists()
    assert not list(tmp_path.iterdir())  # the temporary sibling is gone too
    # and an existing dataset is left exactly as it was
    monkeypatch.setattr(synth, "make_clip", real)
    synthesize(out, **SMALL)
    before = (out / MANIFEST).read_text()
    calls.clear()
    monkeypatch.setattr(synth, "make_clip", interrupted)
    with pytest.raises(KeyboardInterrupt):
        synthesize(
            out,
            **{**SMALL, "solo_objects": ["suitcase", "monitor"], "solo_per_subject": 2},
            overwrite=True,
        )
    assert (out / MANIFEST).read_text() == before and len(Dataset.load(out)) == 1


def test_bad_manifest_values_and_empty_datasets_are_named(tmp_path, capsys):
    ds = synthesize(tmp_path / "ds", **SMALL)
    raw = json.loads((ds.root / MANIFEST).read_text())
    raw["clips"][0]["n_frames"] = "sixty"
    (ds.root / MANIFEST).write_text(json.dumps(raw))
    assert main(["data", "info", str(ds.root)]) == 2
    err = capsys.readouterr().err
    assert f"{ds.root / MANIFEST}: field 'clips[0]'" in err and "'sixty'" in err
    raw["clips"] = []
    (ds.root / MANIFEST).write_text(json.dumps(raw))
    assert main(["data", "check", str(ds.root)]) == 1
    assert "nothing to check" in capsys.readouterr().out
