"""Every ``synagent stageN`` takes the common stage options (a missing one crashed stage3)."""

from __future__ import annotations

import pytest

from sb3_synagent.cli.main import build_parser

COMMON = ["--config", "c.yml", "--out", "o", "--seed", "3", "--overwrite"]


@pytest.mark.parametrize(
    "argv",
    [
        ["stage1", "--dataset", "d"],
        ["stage2", "--teachers", "t", "--dataset", "d", "--pairs", "p"],
        ["stage3", "--teachers", "t", "--dataset", "d"],
    ],
)
def test_stage_commands_parse_the_common_options(argv):
    args = build_parser().parse_args(argv + COMMON)
    assert (args.seed, args.overwrite, str(args.out)) == (3, True, "o")
    assert not build_parser().parse_args(argv + COMMON[:4]).overwrite
