"""Output folders: a rerun continues with the same settings, is refused with others, and a
setting added later at its old-behaviour default does not strand folders made before it."""

from __future__ import annotations

import json

import pytest

from sb3_synagent.common.folders import MARKER, FolderSettingsError, claim_folder

OLD = {"seed": 0, "stage2": {"eval_freq": 64, "inits": ["base", "scratch"]}}


def test_same_settings_continue_and_other_settings_are_refused(tmp_path):
    assert claim_folder(tmp_path / "f", "stage2", OLD, ["base"]) is False
    assert claim_folder(tmp_path / "f", "stage2", OLD, ["base"]) is True
    with pytest.raises(FolderSettingsError, match=r"stage2.eval_freq: 64 -> 65"):
        claim_folder(
            tmp_path / "f", "stage2", {**OLD, "stage2": {**OLD["stage2"], "eval_freq": 65}}, []
        )


def test_a_setting_added_later_at_its_default_continues_a_folder_made_before_it(tmp_path):
    claim_folder(tmp_path / "f", "stage2", OLD, ["base"])  # made before refit_steps existed
    defaults = {"stage2.refit_steps": 0}
    at_default = {**OLD, "stage2": {**OLD["stage2"], "refit_steps": 0}}
    other = {**OLD, "stage2": {**OLD["stage2"], "refit_steps": 256}}
    with pytest.raises(FolderSettingsError, match=r"stage2.refit_steps: '<unset>' -> 256"):
        claim_folder(tmp_path / "f", "stage2", other, [], defaults=defaults)
    with pytest.raises(FolderSettingsError):  # without the declared default: refused as before
        claim_folder(tmp_path / "f", "stage2", at_default, [])
    assert claim_folder(tmp_path / "f", "stage2", at_default, [], defaults=defaults) is True
    marker = json.loads((tmp_path / "f" / MARKER).read_text())
    assert marker["settings"]["stage2"]["refit_steps"] == 0 and marker["owned"] == ["base", MARKER]
    # a real difference beside the added setting is still refused
    changed = {**at_default, "seed": 1}
    claim_folder(tmp_path / "g", "stage2", OLD, [])
    with pytest.raises(FolderSettingsError, match=r"seed: 0 -> 1"):
        claim_folder(tmp_path / "g", "stage2", changed, [], defaults=defaults)
