import json

from sb3_synagent.training.teachers import teacher_runs


def test_a_stage1_folder_gives_its_teachers_from_wherever_it_is_read(tmp_path, monkeypatch):
    # made from /work with --out runs/t1: its summary records paths relative to /work
    made = tmp_path / "work"
    folder = made / "runs" / "t1"
    groups = {
        "all": {"clips": ["a", "b"], "kept": ["a"], "solo": "runs/t1/all/solo_filter"},
        "g2": {"clips": ["c"], "kept": ["c"], "solo": "runs/t1/g2/solo"},
    }
    for name, g in groups.items():
        g["duo"] = f"runs/t1/{name}/duo"
    folder.mkdir(parents=True)
    (folder / "stage1.json").write_text(json.dumps({"groups": groups}))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    got = teacher_runs([folder])
    assert [t.name for t in got] == ["t1/all", "t1/g2"]
    assert [t.run for t in got] == [folder / "all" / "duo", folder / "g2" / "duo"]
    assert [t.solo for t in got] == [folder / "all" / "solo_filter", folder / "g2" / "solo"]
    assert [t.clips for t in got] == [("a",), ("c",)]
