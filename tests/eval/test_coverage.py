"""Observation coverage: hand-worked figures on statistics made from the same states, and
the command on a trained run."""

import json

import numpy as np
import pytest

from sb3_synagent.body.skeleton import body_names
from sb3_synagent.envs import make_scene
from sb3_synagent.eval.coverage import coverage, visited_observations

DUO = "SynAgent/DuoImitation-v0"


def _scene(dataset):
    return make_scene(DUO, dataset=str(dataset.root), hands="none", action_mode="residual")


def test_statistics_of_the_visited_states_fit_and_a_shift_shows_where(agent_dataset):
    env = _scene(agent_dataset)
    x = visited_observations(env, 30, seed=0)
    assert x.shape == (60, env.observation_space("agent_0").shape[0])  # 2 agents a step
    mean, var = x.mean(0), x.var(0)
    varies = var > 1e-4
    # the same states against their own mean and variance: E[(x - m)^2] / v = 1 in every
    # dimension that varies (two trailing extra dimensions, as the slots' one-hot id, ignored)
    rep = coverage(env, np.r_[mean, 0, 0], np.r_[var, 1, 1], 30, seed=0)
    assert rep["samples"] == 60
    rows = rep["terms"]
    assert rows["body_rot"]["median"] == pytest.approx(1.0, abs=1e-3)
    # one body's six body_rot columns (the first body whose six all vary here) moved by 3
    # standard deviations: 1 + 3^2 = 10 for that body, 1 for the others
    start, _ = env.obs_layout()["body_rot"]
    names = body_names("none")
    moved = next(i for i in range(len(names)) if varies[start + 6 * i : start + 6 * i + 6].all())
    cols = np.arange(start + 6 * moved, start + 6 * moved + 6)
    shifted = mean.copy()
    shifted[cols] += 3 * np.sqrt(var[cols])
    bodies = coverage(env, shifted, var, 30, seed=0)["terms"]["body_rot"]["bodies"]
    assert bodies[names[moved]] == pytest.approx(10.0, rel=1e-3)
    other = next(n for i, n in enumerate(names) if i != moved and varies[start + 6 * i])
    assert bodies[other] <= 1.0 + 1e-6
    with pytest.raises(ValueError, match="other observation terms"):
        coverage(env, mean[:10], var[:10], 5)
    env.close()


def test_the_command_reports_a_run_against_its_own_and_another_scene(agent_dataset, tmp_path):
    from sb3_synagent.cli.main import main
    from sb3_synagent.training import run as run_module

    from ..training.test_train import _conf

    run = run_module.train(
        "mappo", DUO, _conf(tmp_path, agent_dataset.root), log_folder=tmp_path, progress=False
    )
    out = tmp_path / "cov"
    args = ["eval", "coverage", "--model", str(run), "--steps", "20", "--out", str(out)]
    assert main(args) == 0
    report = json.loads(out.with_suffix(".json").read_text())
    assert report["samples"] == 40 and report["env_id"] == DUO
    assert "| body_rot |" in out.with_suffix(".md").read_text()
    pair = ["--env", "SynAgent/PairImitation-v0", "--out", str(tmp_path / "pair")]
    assert main(args[:-2] + pair) == 0
    assert json.loads((tmp_path / "pair.json").read_text())["env_id"].startswith("SynAgent/Pair")
    (run / "vecnormalize.npz").unlink()  # as a run trained with normalize: false
    assert main(["eval", "coverage", "--model", str(run)]) == 2
