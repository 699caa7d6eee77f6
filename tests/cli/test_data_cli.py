import json
import subprocess
import sys

import numpy as np
import pytest
import torch

from sb3_synagent.cli.main import main

from ..motion.helpers import intermimic_tensor


def test_synth_info_check(tmp_path, capsys):
    out = tmp_path / "ds"
    assert (
        main(
            [
                "data",
                "synth",
                "--out",
                str(out),
                "--subjects",
                "subj_tall",
                "agent",
                "--solo-per-subject",
                "1",
                "--pairs",
                "1",
            ]
        )
        == 0
    )
    assert main(["data", "info", str(out), "--json"]) == 0
    capsys.readouterr()
    assert main(["data", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["clips"] == 3 and "agent" in info["subsets"]
    assert main(["data", "check", str(out), "--json", "--out", str(tmp_path / "q.json")]) == 0
    report = json.loads(capsys.readouterr().out)
    assert len(report["clips"]) == 3 and report["summary"]["foot_skate_mm"] < 1.0
    assert json.loads((tmp_path / "q.json").read_text()) == report
    assert main(["data", "check", str(out)]) == 0
    table = capsys.readouterr().out
    assert (
        main(
            [
                "data",
                "synth",
                "--out",
                str(out),
                "--subjects",
                "agent",
                "--pairs",
                "0",
                "--solo-per-subject",
                "1",
            ]
        )
        == 2
    )  # refuses to overwrite by default
    assert (
        main(
            [
                "data",
                "synth",
                "--out",
                str(out),
                "--subjects",
                "agent",
                "--pairs",
                "0",
                "--solo-per-subject",
                "1",
                "--overwrite",
            ]
        )
        == 0
    )
    assert "skate mm/fr" in table and table.strip().splitlines()[-1].startswith("all")


def test_import_reports_bad_files_and_strict_fails(synth_dataset, tmp_path, capsys):
    solo = next(c for c in synth_dataset.iter_clips() if c.n_agents == 1)
    src = tmp_path / "src"
    src.mkdir()
    x = intermimic_tensor(solo)
    torch.save(torch.as_tensor(x, dtype=torch.float32), src / "s1_woodchair_000.pt")
    x[3, 10] = np.nan
    torch.save(torch.as_tensor(x, dtype=torch.float32), src / "s1_woodchair_001.pt")
    assert (
        main(
            [
                "data",
                "import",
                "intermimic",
                str(src),
                "--out",
                str(tmp_path / "o"),
                "--catalogue-objects",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "imported 1 clip(s), 1 bad file(s)" in out and "s1_woodchair_001.pt" in out
    assert (
        main(
            [
                "data",
                "import",
                "intermimic",
                str(src),
                "--out",
                str(tmp_path / "o2"),
                "--strict",
                "--catalogue-objects",
            ]
        )
        == 2
    )
    assert "local_rot_expmap" in capsys.readouterr().err


def test_core4d_without_fps_says_why(tmp_path, capsys):
    assert main(["data", "import", "core4d", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--fps" in err and "--up-axis" in err and "never guess" in err


def test_console_script_is_installed(tmp_path):
    exe = [sys.executable, "-m", "sb3_synagent.cli.main", "--version"]
    out = subprocess.run(exe, capture_output=True, text=True, check=True).stdout
    assert out.startswith("sb3-synagent ")


@pytest.mark.parametrize("missing", ["nowhere"])
def test_missing_dataset_is_a_clear_error(tmp_path, capsys, missing):
    assert main(["data", "info", str(tmp_path / missing)]) == 2
    assert "no dataset manifest" in capsys.readouterr().err
