"""``backend: "warp"`` through the unchanged training stack, on Warp's CPU device: the shipped
tiny Stage I duo entry (MAPPO, CentralValuePolicy) and the tiny steering Stage III entry
(DAggerPPO, CVAEPolicy, a TeacherBank, the DAgger schedule and the reward switch) each run a
few updates into run folders; the backend is recorded and checked like every other value."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

pytest.importorskip("mujoco_warp", reason="MuJoCo Warp not installed (pip install '.[gpu]')")

from sb3_synagent.common.schema import ConfigValueError  # noqa: E402
from sb3_synagent.pipeline.stage3 import TRAJ, run_stage3  # noqa: E402
from sb3_synagent.training.run import train  # noqa: E402
from sb3_synagent.training.runs import RunInfo  # noqa: E402
from sb3_synagent.wrappers.warp_vec import WarpSelfPlayVecEnv  # noqa: E402
from tests.conftest import WARP_DEVICE  # noqa: E402

pytestmark = pytest.mark.slow  # trains (and compiles MuJoCo Warp's kernels once)
CONFIGS = Path(__file__).parents[2] / "zoo_configs"
FEW = {"n_envs": 2, "n_steps": 32, "batch_size": 64, "n_epochs": 1}
DUO = "SynAgent/DuoImitation-v0"


def _entry(file: str, key: str, **change):
    entry = yaml.safe_load((CONFIGS / file).read_text())[key]
    return {**entry, **FEW, "backend": "warp", **change}


def test_the_tiny_stage1_duo_entry_trains_on_warp(agent_dataset, tmp_path):
    solo = [e for e in agent_dataset.clips if e.n_agents == 1]
    clips = [e.name for e in solo if e.object == solo[0].object]
    conf = tmp_path / "duo.yml"
    conf.write_text(yaml.safe_dump({DUO: _entry("stage1_tiny.yml", DUO, n_timesteps=256)}))
    env = {"dataset": str(agent_dataset.root), "clips": clips}
    run = train("mappo", DUO, conf, 256, env_overrides=env, run_dir=tmp_path / "duo",
                progress=False, device=WARP_DEVICE)  # fmt: skip
    info = RunInfo.read(run)
    assert info.entry["backend"] == "warp" and (run / "final.zip").exists()
    rows = (run / "progress.csv").read_text().splitlines()
    assert len(rows) >= 3  # a header and a row per update (256 steps of 2 x 2 x 32)


def test_the_tiny_steering_student_trains_on_warp(agent_dataset, tmp_path):
    teacher_conf = tmp_path / "teacher.yml"
    pair = "SynAgent/PairImitation-v0"
    teacher_entry = {**FEW, "n_envs": 1, "normalize": True, "policy": "CentralValuePolicy",
                     "policy_kwargs": {"net_arch": {"pi": [32], "vf": [32]}},
                     "env_kwargs": {"action_mode": "residual"}}  # fmt: skip
    teacher_conf.write_text(yaml.safe_dump({pair: teacher_entry}))
    clips = [e.name for e in agent_dataset.clips if e.n_agents == 2]
    env = {"dataset": str(agent_dataset.root), "clips": clips}
    teacher = train("mappo", pair, teacher_conf, 64, env_overrides=env,
                    run_dir=tmp_path / "teacher", progress=False, device=WARP_DEVICE)  # fmt: skip
    student = _entry("stage3_tiny_steering.yml", TRAJ, n_timesteps=256, bc_rounds=1)
    student["policy_kwargs"] = {**student["policy_kwargs"], "net_arch": {"pi": [32], "vf": [32]},
                                "latent_dim": 4, "encoder_arch": [16]}  # fmt: skip
    settings = {"switch_round": 1, "ablations": [], "baselines": [], "paths": {}}
    conf = tmp_path / "stage3.yml"
    conf.write_text(yaml.safe_dump({"stage3": settings, TRAJ: student}))
    out = run_stage3([teacher], agent_dataset.root, conf, tmp_path / "s3", progress=False,
                     device=WARP_DEVICE)  # fmt: skip
    info = RunInfo.read(out / "student")
    assert info.entry["backend"] == "warp" and (out / "student" / "final.zip").exists()
    assert (out / "control.md").exists()


def test_a_backend_typo_is_named_with_its_choices(tmp_path):
    conf = tmp_path / "duo.yml"
    conf.write_text(yaml.safe_dump({DUO: _entry("stage1_tiny.yml", DUO, backend="wrap")}))
    with pytest.raises(ConfigValueError, match=r"backend.*wrap"):
        train("mappo", DUO, conf, 64, env_overrides={"dataset": "x"}, run_dir=tmp_path / "r",
              progress=False)  # fmt: skip


def test_the_factory_makes_the_warp_vec_env(agent_dataset):
    from sb3_synagent.wrappers import make_selfplay_env

    clips = [e.name for e in agent_dataset.clips if e.n_agents == 2]
    env = {"dataset": str(agent_dataset.root), "clips": clips}
    vec = make_selfplay_env(
        "SynAgent/PairImitation-v0", 2, env, seed=0, backend="warp", device=WARP_DEVICE
    )
    assert isinstance(vec, WarpSelfPlayVecEnv) and vec.num_envs == 4
    vec.close()
