"""The PD-tracking data filter: its rule by hand, every clip played in the scene of its number
of people, and the filtered dataset written byte for byte with the rule and each PD episode."""

from __future__ import annotations

import json

import pytest

from sb3_synagent.eval.imitation import EpisodeResult
from sb3_synagent.eval.pd_filter import PDRule, pd_episodes
from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.motion.excerpt import excerpt_dataset
from sb3_synagent.motion.merge import select_clips


def _ep(length: int, success: bool) -> EpisodeResult:
    return EpisodeResult("c", "s", success, length, 0.0, 0.0, 0.0, "clip_end")


def test_the_rule_keeps_long_enough_incomplete_episodes():
    rule = PDRule(15)
    assert not rule.keeps(_ep(14, False))
    assert rule.keeps(_ep(15, False))
    assert not rule.keeps(_ep(60, True))  # completed: nothing to learn
    assert PDRule(15, incomplete=False).keeps(_ep(60, True))
    assert not PDRule(15, incomplete=False).keeps(_ep(14, True))
    for bad, err in ((0, ValueError), (-3, ValueError), (1.5, TypeError), (True, TypeError)):
        with pytest.raises(err, match="min_steps"):
            PDRule(bad)


@pytest.fixture(scope="module")
def short(agent_dataset, tmp_path_factory):
    """The agent's two solo clips and its pair clip, cut to 1 s around the lift."""
    out = tmp_path_factory.mktemp("pdf") / "short"
    ds, _ = excerpt_dataset(agent_dataset.root, out, seconds=1.0, lead=0.5)
    assert {e.n_agents for e in ds.clips} == {1, 2}
    return ds


def test_every_clip_is_played_once_in_the_scene_of_its_people(short):
    results = pd_episodes(short.root, {"hands": "none"})
    assert [r.clip for r in results] == short.names()
    for r, entry in zip(results, short.clips):
        assert r.subset == entry.subset
        assert 1 <= r.length <= entry.n_frames - 1  # from frame 0 to the clip's end at most
        assert r.success == (r.termination == "clip_end")
    # the same scene options, the same episodes
    again = pd_episodes(short.root, {"hands": "none"})
    assert [(r.length, r.termination) for r in again] == [
        (r.length, r.termination) for r in results
    ]


def test_the_cli_writes_the_kept_clips_and_why(short, tmp_path, capsys):
    from sb3_synagent.cli.main import main

    results = {r.clip: r for r in pd_episodes(short.root, {"hands": "none"})}
    cut = sorted(r.length for r in results.values())[1]  # keeps the longer episodes
    out = tmp_path / "kept"
    args = ["data", "filter", str(short.root), "--out", str(out), "--pd-min-steps", str(cut)]
    args += ["--keep-complete", "--env-kwargs", "hands:none"]
    assert main(args) == 0
    want = [n for n in short.names() if results[n].length >= cut]
    kept = Dataset.load(out)
    assert kept.names() == want
    for entry in kept.clips:
        assert (out / entry.file).read_bytes() == (short.root / entry.file).read_bytes()
    made = json.loads((out / "dataset.json").read_text())["created_by"]["select"]
    assert made["source"] == str(short.root)
    record = made["pd_filter"]
    assert record["rule"] == {"pd_min_steps": cut, "incomplete": False}
    assert record["env_kwargs"] == {"hands": "none"}
    assert {n: v["length"] for n, v in record["pd"].items()} == {
        n: r.length for n, r in results.items()
    }
    assert [n for n, v in record["pd"].items() if v["kept"]] == want
    assert main(args) == 2  # an existing dataset is refused, not replaced
    assert "--overwrite" in capsys.readouterr().err
    # a rule no clip passes writes nothing
    longest = max(r.length for r in results.values())
    none = ["data", "filter", str(short.root), "--out", str(tmp_path / "none")]
    assert main(none + ["--pd-min-steps", str(longest + 1), "--keep-complete"]) == 1
    assert not (tmp_path / "none").exists()


def test_select_clips_names_an_unknown_clip(short, tmp_path):
    with pytest.raises(KeyError, match="'nope' is not a clip of"):
        select_clips(short.root, ["nope"], tmp_path / "x")
    with pytest.raises(ValueError, match="no clips"):
        select_clips(short.root, [], tmp_path / "y")
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
