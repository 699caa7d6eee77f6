"""The benchmark scripts run (a few steps each; their figures are measured by hand)."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_physics_settings_prints_a_row_per_variant(monkeypatch, capsys):
    argv = [
        "physics_settings.py",
        "--steps",
        "20",
        "--random-steps",
        "20",
        "--variants",
        "90x3",
        "120x4-0.2.0",
    ]
    monkeypatch.setattr(sys, "argv", argv)
    runpy.run_path(str(ROOT / "benchmarks" / "physics_settings.py"), run_name="__main__")
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| ")]
    assert [r.split(" | ")[0] for r in rows[1:]] == ["| 90x3", "| 120x4-0.2.0"]
    assert all(r.count("|") == 10 for r in rows)


def test_humanoid_stability_prints_a_row_per_setting(monkeypatch, capsys):
    argv = [
        "humanoid_stability.py",
        "--steps",
        "5",
        "--settings",
        "1/120 s x 4, armature 0.02 (0.2.0)",
    ]
    monkeypatch.setattr(sys, "argv", argv)
    runpy.run_path(str(ROOT / "benchmarks" / "humanoid_stability.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "| 1/120 s x 4, armature 0.02 (0.2.0) | 0 of 4 |" in out


def test_the_throughput_benchmark_imports_a_tree_wholly_from_that_tree(tmp_path):
    """The baseline commit is measured with its own package, wrappers and callbacks included
    (the editable install would map those two folders to this checkout)."""
    import subprocess

    bench = runpy.run_path(str(ROOT / "benchmarks" / "training_throughput.py"))
    tree = tmp_path / "tree"
    for sub in ("sb3_synagent", "wrappers", "callbacks"):
        (tree / sub).mkdir(parents=True)
        (tree / sub / "__init__.py").write_text(f"WHERE = {sub!r}\n")
    path = bench["_overlay"](tree, tmp_path / "overlay")
    code = (
        "import sb3_synagent.wrappers as w, sb3_synagent.callbacks as c; "
        "print(w.__file__, c.__file__)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env={"PYTHONPATH": str(path), "PATH": ""},
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert [str(Path(f).resolve()) for f in out] == [
        str((tree / "wrappers" / "__init__.py").resolve()),
        str((tree / "callbacks" / "__init__.py").resolve()),
    ]


def test_stage3_throughput_prints_both_algorithms(monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    monkeypatch.setattr(sys, "argv", ["stage3_throughput.py", "--runs", "1", "--updates", "1"])
    runpy.run_path(str(ROOT / "benchmarks" / "stage3_throughput.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "| 1 | MAPPO (Stage I) |" in out and "| 1 | DAgger-PPO, cVAE student, 1 teacher |" in out
    assert "more time per step" in out


@pytest.mark.slow
def test_the_gpu_throughput_benchmark_prints_a_row_per_size(monkeypatch, capsys):
    pytest.importorskip("mujoco_warp", reason="MuJoCo Warp not installed (pip install '.[gpu]')")
    argv = ["gpu_throughput.py", "--device", "cpu", "--sizes", "2", "--updates", "1"]
    monkeypatch.setattr(sys, "argv", [*argv, "--seconds", "60"])
    runpy.run_path(str(ROOT / "benchmarks" / "gpu_throughput.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "CPU backend (C MuJoCo, 4 scenes), MAPPO training:" in out
    row = [r.split() for r in out.splitlines() if r.strip().startswith("2 ")]
    assert len(row) == 1 and len(row[0]) == 4, out
    assert all(float(x.replace(",", "")) > 0 for x in row[0][1:]), out
