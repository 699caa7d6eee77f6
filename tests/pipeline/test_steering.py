"""The steering pipeline (``synagent steering``): from nothing to the held-out table on a few
steps, a rerun that trains nothing, a refused rerun, and bad settings named first."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from sb3_synagent.common.folders import FolderSettingsError
from sb3_synagent.common.schema import ConfigValueError
from sb3_synagent.eval.steering import HELDOUT_PATHS
from sb3_synagent.motion.dataset import MANIFEST, Dataset
from sb3_synagent.pipeline.steering import PAIR, TRAJ, plan_steering, run_steering

SHIPPED = Path(__file__).parents[2] / "zoo_configs" / "stage3_steering.yml"
SMALL = {"n_steps": 64, "batch_size": 128, "n_epochs": 1, "n_envs": 2}


def _conf(tmp_path: Path, **steering) -> Path:
    """The shipped file on a few steps: one pair, one short route, 2 s excerpts."""
    data = yaml.safe_load(SHIPPED.read_text())
    small = {"pairs": 1, "routes": ["1,0,1,0,0.5"], "excerpt_seconds": 2.0, "excerpt_lead": -1.0}
    small.update(heldout_pairs=1, heldout_route="1,0,1,0,0.5", heldout_seconds=2.0)
    data["steering"].update({**small, **steering})
    data[PAIR].update(n_timesteps=256, **SMALL)
    data[TRAJ].update(n_timesteps=256, bc_rounds=1, **SMALL)
    data["stage3"].update(switch_round=1)
    path = tmp_path / "steering.yml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_shipped_file_plans():
    plan = plan_steering(SHIPPED, "never_written", device="cpu")
    assert plan.settings.base == "pretrained:stage1-tiny"
    assert len(plan.settings.routes) == 5 and plan.settings.heldout_seed != plan.settings.seed
    assert not Path("never_written").exists()


@pytest.mark.parametrize(
    "change, names",
    [
        ({"heldout_seed": 11}, "heldout_seed"),
        ({"routes": ["1,200,1,1"]}, "routes"),
        ({"heldout_speed": 50.0}, "heldout_speed"),
        ({"compare": ["pretrained:no-such-model"]}, "no-such-model"),
        ({"excerpt_second": 8.0}, "excerpt_second"),
        ({"teachers": "per_person"}, "teachers"),
        ({"student_clips": "every"}, "student_clips"),
        ({"excerpt_before_set_down": "maybe"}, "excerpt_before_set_down"),
    ],
)
def test_a_bad_setting_is_named_before_any_folder(tmp_path, change, names):
    with pytest.raises((ValueError, ConfigValueError), match=names):
        plan_steering(_conf(tmp_path, **change), tmp_path / "run", device="cpu")
    assert not (tmp_path / "run").exists()


@pytest.mark.slow  # synthesises, retargets and trains every phase
def test_from_nothing_to_the_heldout_table_then_a_rerun(tmp_path):
    conf, out = _conf(tmp_path, student_clips="kept"), tmp_path / "run"
    run_steering(conf, out, progress=False, device="cpu")
    for name in ("people", "agent", "clips", "heldout/clips"):
        assert (out / name / MANIFEST).exists(), name
    report = json.loads((out / "filter.json").read_text())
    assert report["kept"] and set(report["kept"]) <= set(report["lengths"])
    assert min(report["lengths"][c] for c in report["kept"]) >= report["mean"]
    student = yaml.safe_load((out / "configs" / "stage3.yml").read_text())
    assert student[TRAJ]["env_kwargs"]["clips"] == report["kept"]
    assert (out / "stage3" / "student" / "final.zip").exists()
    table = json.loads((out / "heldout" / "control.json").read_text())
    methods = set(table["episodes"])
    shipped = {"pretrained:stage3-steering", "pretrained:stage3-tiny-steering"}
    assert {"zero action", "untrained student", *shipped} <= methods
    assert any(m.startswith("CooHOI") for m in methods) and len(methods) == 6
    for episodes in table["episodes"].values():  # the start's own path, then every held-out one
        assert sorted(e["trajectory"] for e in episodes) == sorted(["new clip", *HELDOUT_PATHS])
    # the held-out starts come from their own seed: other people carrying (names can repeat)
    trained, held = Dataset.load(out / "clips"), Dataset.load(out / "heldout" / "clips")
    ours = trained.clip(trained.clips[0].name)
    for entry in held.clips:
        theirs = held.clip(entry.name)
        assert not np.allclose(theirs.agents[0].root_pos[0], ours.agents[0].root_pos[0])
    summary = json.loads((out / "steering.json").read_text())
    assert summary["kept"] == report["kept"] and "git_revision" in json.dumps(summary)

    before = (out / "teacher" / "final.zip").stat().st_mtime_ns
    run_steering(conf, out, progress=False, device="cpu")  # every phase there: nothing redone
    assert (out / "teacher" / "final.zip").stat().st_mtime_ns == before
    with pytest.raises(FolderSettingsError):
        run_steering(_conf(tmp_path, student_clips="all"), out, progress=False, device="cpu")


def test_teachers_per_pair_group_the_clips_by_their_people(tmp_path):
    from sb3_synagent.motion.synthetic import synthesize
    from sb3_synagent.pipeline.steering import teacher_groups

    synthesize(
        tmp_path / "people", seed=11, solo_per_subject=0, pairs=2, pair_objects=["box_long"],
        routes=["1,0,1,0,1", "1,45,1,1,1"], branch_speeds=[0.6], progress=False,
    )  # fmt: skip
    groups = teacher_groups(tmp_path / "people", "per_pair")
    assert list(groups) == ["subj_tall+subj_short", "subj_short+subj_longarm"]
    assert all(len(v or []) == 2 for v in groups.values())  # a pair's two routes each
    for name, clips in groups.items():
        assert all(c.startswith("pair_" + name.replace("+", "_")) for c in clips or [])
    assert teacher_groups(tmp_path / "people", "one") == {"teacher": None}
    ds = Dataset.load(tmp_path / "people")  # a clip made without the people recorded
    clip = ds.clip(ds.clips[0].name)
    clip.meta.pop("people")
    ds.add_clip(clip)
    ds.save()
    with pytest.raises(ValueError, match=re.escape(f"'{clip.name}' has no 'people'")):
        teacher_groups(tmp_path / "people", "per_pair")


def test_each_teacher_keeps_its_clips_by_its_own_mean():
    from sb3_synagent.pipeline.steering import filter_markdown, merge_filters

    a = {"lengths": {"a1": 10, "a2": 30}, "mean": 20.0, "kept": ["a2"]}
    b = {"lengths": {"b1": 90, "b2": 70, "b3": 80}, "mean": 80.0, "kept": ["b1", "b3"]}
    report = merge_filters({"A": a, "B": b})
    assert report["kept"] == ["a2", "b1", "b3"]  # a2 (30) is below the mean of all (56)
    assert report["mean"] == pytest.approx(56.0)
    assert report["teachers"]["A"] == {"mean": 20.0, "kept": ["a2"]}
    assert "- B: mean 80.0, kept 2" in filter_markdown(report)


@pytest.mark.slow  # two teachers trained, then the student from both
def test_a_teacher_per_pair_each_on_its_own_clips_then_one_student_on_every_clip(tmp_path):
    conf = _conf(tmp_path, pairs=2, teachers="per_pair", student_clips="all", compare=[])
    data = yaml.safe_load(conf.read_text())
    data["stage3"]["baselines"] = []
    conf.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "run"
    run_steering(conf, out, progress=False, device="cpu")
    names = ["subj_tall+subj_short", "subj_short+subj_longarm"]
    report = json.loads((out / "filter.json").read_text())
    assert list(report["teachers"]) == names and not (out / "teacher").exists()
    for name in names:
        config = json.loads((out / "teachers" / name / "config.json").read_text())
        own = config["env_kwargs"]["clips"]
        assert own and all(c.startswith("pair_" + name.replace("+", "_")) for c in own)
        assert set(report["teachers"][name]["kept"]) <= set(own)
    summary = json.loads((out / "stage3" / "stage3.json").read_text())
    assert sorted(t["name"] for t in summary["teachers"]) == sorted(names)
    assert (out / "stage3" / "student" / "final.zip").exists()
    every = [e.name for e in Dataset.load(out / "clips").clips]
    student = json.loads((out / "stage3" / "student" / "config.json").read_text())
    assert sorted(student["env_kwargs"]["clips"]) == sorted(every)  # not only the kept ones
    written = yaml.safe_load((out / "configs" / "stage3.yml").read_text())[TRAJ]
    assert "clips" not in written["env_kwargs"]


def test_the_generators_put_down_is_cut_from_the_excerpts_when_asked(tmp_path):
    """A straight 1.5 m carry at 0.6 m/s held 1 s: 8 s from 1.8 s after the lift run on into
    the put-down squat, unless ``before_set_down`` ends them where the box starts down."""
    from sb3_synagent.motion.excerpt import excerpt_dataset
    from sb3_synagent.motion.synthetic import synthesize

    synthesize(
        tmp_path / "people", seed=11, solo_per_subject=0, pairs=1, pair_objects=["box_long"],
        routes=["1.5,0,1,0,1"], branch_speeds=[0.6], progress=False,
    )  # fmt: skip
    for name, cut in (("whole", False), ("cut", True)):
        excerpt_dataset(tmp_path / "people", tmp_path / name, 8.0, -1.8, before_set_down=cut)
    whole, cut = (Dataset.load(tmp_path / n) for n in ("whole", "cut"))
    a, b = whole.clip(whole.clips[0].name), cut.clip(cut.clips[0].name)
    carried = np.median(a.object_pos[:60, 2])
    assert a.n_frames == 241 and a.object_pos[-1, 2] < carried - 0.5  # the box back down
    assert 100 < b.n_frames < 241 and b.object_pos[-1, 2] > carried - 0.05
    np.testing.assert_array_equal(b.object_pos, a.object_pos[: b.n_frames])
    pelvis = [c.agents[i].body_pos[:, 0, 2] for c in (a, b) for i in range(2)]
    assert min(p.min() for p in pelvis[:2]) < 0.6 < min(p.min() for p in pelvis[2:])  # no squat
