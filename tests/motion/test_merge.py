"""Merged datasets: every clip byte for byte, the object tables joined, clashes refused."""

from __future__ import annotations

import json

import pytest

from sb3_synagent.motion.merge import merge_datasets
from sb3_synagent.motion.synthetic import synthesize


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("merge")
    solo = synthesize(tmp / "solo", seed=0, subjects=["agent"], solo_per_subject=2, pairs=0)
    pairs = synthesize(tmp / "pairs", seed=1, subjects=["agent"], solo_per_subject=0, pairs=1)
    return solo, pairs


def test_every_clip_and_object_of_both(two, tmp_path):
    solo, pairs = two
    merged = merge_datasets([solo.root, pairs.root], tmp_path / "all")
    assert sorted(merged.names()) == sorted(solo.names() + pairs.names())
    assert set(merged.objects) == set(solo.objects) | set(pairs.objects)
    for src in (solo, pairs):
        for entry in src.clips:
            want = (src.root / entry.file).read_bytes()
            assert (merged.root / entry.file).read_bytes() == want
            assert merged.clip(entry.name).n_frames == entry.n_frames
    made = json.loads((merged.root / "dataset.json").read_text())["created_by"]["merge"]
    assert [m["source"] for m in made] == [str(solo.root), str(pairs.root)]


def test_clashes_are_named_and_nothing_is_written(two, tmp_path):
    solo, pairs = two
    with pytest.raises(ValueError, match=f"clip '{solo.names()[0]}' is in both"):
        merge_datasets([solo.root, solo.root], tmp_path / "twice")
    assert not (tmp_path / "twice").exists()
    # the same clips under other names, one object defined otherwise
    import shutil

    clash = tmp_path / "clash"
    shutil.copytree(solo.root, clash)
    raw = json.loads((clash / "dataset.json").read_text())
    name = next(iter(raw["objects"]))
    other = "stool" if raw["objects"][name].get("name") != "stool" else "bucket_small"
    raw["objects"][name] = {"kind": "catalogue", "name": other}
    raw["clips"] = [{**c, "name": c["name"] + "_x"} for c in raw["clips"]]
    (clash / "dataset.json").write_text(json.dumps(raw))
    with pytest.raises(ValueError, match=f"object '{name}' is defined differently"):
        merge_datasets([solo.root, clash], tmp_path / "clashed")
    assert not (tmp_path / "clashed").exists()
    with pytest.raises(ValueError, match="at least two"):
        merge_datasets([solo.root], tmp_path / "one")


def test_the_cli_merges_and_refuses_an_existing_dataset(two, tmp_path, capsys):
    from sb3_synagent.cli.main import main

    solo, pairs = two
    args = ["data", "merge", str(solo.root), str(pairs.root), "--out", str(tmp_path / "m")]
    assert main(args) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(args) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(args + ["--overwrite"]) == 0
