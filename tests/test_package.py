"""The package's shape: plugin folders import under sb3_synagent, layers depend one way."""

import ast
import runpy
from pathlib import Path

import pytest

import sb3_synagent

ROOT = Path(__file__).resolve().parents[1]
RL_MODULES = ("stable_baselines3", "gymnasium", "pettingzoo", "sb3_contrib", "rl_zoo3", "optuna")


def test_plugin_folders_install_under_the_package():
    import sb3_synagent.callbacks as callbacks
    import sb3_synagent.wrappers as wrappers

    assert Path(wrappers.__file__).parent == ROOT / "wrappers"
    assert Path(callbacks.__file__).parent == ROOT / "callbacks"
    assert sb3_synagent.__version__


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("layer", ["body", "objects", "motion", "retarget", "common"])
def test_data_layers_import_no_rl_code(layer):
    for path in (ROOT / "sb3_synagent" / layer).rglob("*.py"):
        bad = {n for n in _imports(path) if n.split(".")[0] in RL_MODULES}
        assert not bad, f"{path.relative_to(ROOT)} imports RL code: {bad}"


@pytest.mark.parametrize("layer", ["sim", "envs"])
def test_simulation_layers_know_nothing_of_sb3(layer):
    for path in (ROOT / "sb3_synagent" / layer).rglob("*.py"):
        bad = {
            n
            for n in _imports(path)
            if n.split(".")[0] in ("stable_baselines3", "sb3_contrib", "rl_zoo3")
        }
        assert not bad, f"{path.relative_to(ROOT)} imports SB3: {bad}"


LAYERS = [
    "common",
    "body",
    "objects",
    "motion",
    "retarget",
    "sim",
    "envs",
    "wrappers",
    "policies",
    "algos",
    "eval",
    "callbacks",
    "training",
    "pipeline",
]
PLUGIN_FOLDERS = {"wrappers", "callbacks"}  # top-level folders installed under the package


def test_every_package_folder_has_a_layer():
    folders = {
        p.name
        for p in (ROOT / "sb3_synagent").iterdir()
        if p.is_dir() and (p / "__init__.py").exists()
    } | PLUGIN_FOLDERS
    assert folders - {"cli"} == set(LAYERS)


def test_setup_cfg_lists_every_package():
    import configparser

    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    listed = set(cfg["options"]["packages"].split())
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in (ROOT / "sb3_synagent").rglob("__init__.py")
    }
    found |= {f"sb3_synagent.{f}" for f in PLUGIN_FOLDERS}
    assert found <= listed, f"missing from setup.cfg packages: {sorted(found - listed)}"


def test_lower_layers_never_import_upper_ones():
    order = LAYERS
    for i, layer in enumerate(order):
        above = {f"sb3_synagent.{u}" for u in order[i + 1 :]} | {"sb3_synagent.cli"}
        folder = ROOT / layer if layer in PLUGIN_FOLDERS else ROOT / "sb3_synagent" / layer
        for path in folder.rglob("*.py"):
            bad = {n for n in _imports(path) if any(n.startswith(a) for a in above)}
            assert not bad, f"{path.relative_to(ROOT)} imports a higher layer: {bad}"


@pytest.mark.parametrize("script", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_examples_run(script, capsys):
    runpy.run_path(str(script), run_name="__main__")
    assert capsys.readouterr().out.strip()
