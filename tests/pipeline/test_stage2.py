"""Stage II part 1 end to end on a few steps: teachers from runs, the base model, its table,
the BC curve, a rerun, a refused rerun, and DAgger-PPO resumed from a checkpoint."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from sb3_synagent.common.folders import FolderSettingsError
from sb3_synagent.pipeline.adaptation import CENTRAL, LABELS, PAIR
from sb3_synagent.pipeline.stage2 import DUO, run_stage2
from sb3_synagent.training.run import train

pytestmark = pytest.mark.slow  # trains every stage's runs end to end

NET = {"log_std_init": -1.6, "net_arch": {"pi": [32], "vf": [32]}}
ENV = {"action_mode": "residual", "max_episode_steps": 40}


def _teacher_conf(tmp_path):
    path = tmp_path / "teacher.yml"
    entry = {
        "n_timesteps": 128,
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 1,
        "n_envs": 1,
        "normalize": True,
        "policy": "CentralValuePolicy",
        "policy_kwargs": NET,
        "env_kwargs": ENV,
    }
    path.write_text(yaml.safe_dump({DUO: entry}))
    return path


def _stage2_conf(tmp_path, **extra):
    entry = {
        "n_timesteps": 256,
        "n_steps": 32,
        "batch_size": 64,
        "n_epochs": 2,
        "n_envs": 2,
        "normalize": True,
        "policy": "CentralValuePolicy",
        "policy_kwargs": NET,
        "env_kwargs": ENV,
        "schedule": "intermimic",
        "kappa": 1,
        "eps": 2,
        "bc_rounds": 100,
        "learning_rate": 1e-3,
        **extra,
    }
    pair = {
        "n_timesteps": 128,
        "n_steps": 32,
        "batch_size": 64,
        "n_epochs": 1,
        "n_envs": 1,
        "normalize": True,
        "policy": "CentralValuePolicy",
        "policy_kwargs": NET,
        "env_kwargs": ENV,
    }
    central = {**pair, "policy": "MlpPolicy", "policy_kwargs": NET, "batch_size": 32}
    path = tmp_path / "stage2_test.yml"
    conf = {
        "stage2": {"eval_freq": 64, "pair_per_subset": False},
        DUO: entry,
        PAIR: pair,
        CENTRAL: central,
    }
    path.write_text(yaml.safe_dump(conf))
    return path


@pytest.fixture(scope="module")
def teachers(agent_dataset, tmp_path_factory):
    """Two duo runs, each on one of the dataset's one-person clips."""
    tmp = tmp_path_factory.mktemp("teachers")
    clips = sorted(e.name for e in agent_dataset.clips if e.n_agents == 1)
    conf = _teacher_conf(tmp)
    runs = []
    for i, clip in enumerate(clips[:2]):
        env = {"dataset": str(agent_dataset.root), "clips": [clip]}
        runs.append(
            train(
                "mappo", DUO, conf, seed=i, env_overrides=env, run_dir=tmp / f"t{i}", progress=False
            )
        )
    return runs, clips[:2]


def test_stage2_distils_two_teachers_into_a_base_model(agent_dataset, teachers, tmp_path):
    runs, clips = teachers
    conf, out = _stage2_conf(tmp_path), tmp_path / "s2"
    run_stage2(runs, agent_dataset.root, conf, out, progress=False)
    summary = json.loads((out / "stage2.json").read_text())
    assert [t["name"] for t in summary["teachers"]] == ["t0", "t1"]
    assert all(len(t["weights_sha256"]) == 64 for t in summary["teachers"])
    rows = json.loads((out / "distillation.json").read_text())["rows"]
    assert [(r["group"], r["clips"]) for r in rows] == [("t0", 1), ("t1", 1)]
    assert all(r["base_ep_len"] > 0 and r["teacher_ep_len"] > 0 for r in rows)
    assert (out / "bc.png").stat().st_size > 1000
    assert "| t0 | 1 |" in (out / "distillation.md").read_text()
    base = json.loads((out / "base" / "config.json").read_text())
    assert base["algo"] == "dagger" and sorted(base["env_kwargs"]["clips"]) == clips
    progress = (out / "base" / "progress.csv").read_text()
    assert "dagger/beta" in progress.splitlines()[0] and "train/bc_mse" in progress
    # the same command again: kept as it is; other settings: refused
    stamp = (out / "base" / "final.zip").stat().st_mtime_ns
    run_stage2(runs, agent_dataset.root, conf, out, progress=False)
    assert (out / "base" / "final.zip").stat().st_mtime_ns == stamp
    with pytest.raises(FolderSettingsError, match="steps"):
        run_stage2(runs, agent_dataset.root, conf, out, progress=False, steps=512)


def test_teachers_of_another_action_mode_are_marked_for_conversion(agent_dataset, teachers):
    from sb3_synagent.envs import make_scene
    from sb3_synagent.envs.config import ActionConvention
    from sb3_synagent.training.teachers import teacher_bank, teacher_runs
    from sb3_synagent.wrappers.selfplay import slot_space

    runs, clips = teachers
    scene = make_scene(DUO, **{**ENV, "dataset": str(agent_dataset.root), "clips": clips})
    args = (teacher_runs(runs), slot_space(scene), scene.action_space("agent_0"), 2)
    scene.close()
    same = teacher_bank(*args, ActionConvention("residual", 0.25, None))
    assert all(t.convention is None for t in same.teachers)
    other = teacher_bank(*args, ActionConvention("absolute", 0.25, None))
    assert all(t.convention == ActionConvention("residual", 0.25, None) for t in other.teachers)


def test_a_run_evaluated_in_a_scene_of_another_action_mode_acts_by_its_own(agent_dataset, teachers):
    """The distillation table evaluates residual teachers in the absolute student's scene (and
    the adaptation's InterMimic-style row a solo teacher in the pair scene): their actions
    are converted, so the episode is the one they make in their own scene."""
    from sb3_synagent.envs import make_scene
    from sb3_synagent.eval.imitation import evaluate
    from sb3_synagent.training.runs import actor_from_run

    runs, clips = teachers
    results = {}
    for mode in ("residual", "absolute"):
        env = make_scene(
            DUO, **{**ENV, "action_mode": mode, "dataset": str(agent_dataset.root), "clips": clips}
        )
        actor = actor_from_run(runs[0], env)
        assert (actor.convention is None) == (mode == "residual")
        results[mode] = evaluate(env, actor, clips[:1])[0]
        env.close()
    own, converted = results["residual"], results["absolute"]
    assert converted.length == own.length and converted.termination == own.termination
    assert converted.reward == pytest.approx(own.reward, rel=1e-3)


def test_a_policy_is_not_continued_in_another_action_mode(agent_dataset, teachers):
    from sb3_synagent.algos import MAPPO
    from sb3_synagent.pipeline.starts import continue_from, start_from_solo
    from sb3_synagent.wrappers import make_selfplay_env

    runs, _ = teachers
    kwargs = {**ENV, "action_mode": "absolute", "dataset": str(agent_dataset.root)}
    vec = make_selfplay_env(DUO, 1, kwargs, 0)
    model = MAPPO("CentralValuePolicy", vec, policy_kwargs=NET, device="cpu")
    for init in (continue_from(runs[0]), start_from_solo(runs[0])):
        with pytest.raises(ValueError, match=r"t0: its policy acts by residual PD targets"):
            init(model)
    vec.close()


def test_dagger_resumes_with_its_schedule_and_acts_the_same(agent_dataset, teachers, tmp_path):
    from sb3_synagent.algos import DAggerPPO
    from sb3_synagent.callbacks.checkpoint import latest_checkpoint, resume, save_checkpoint
    from sb3_synagent.envs.registry import scene_config
    from sb3_synagent.training.teachers import teacher_bank, teacher_runs
    from sb3_synagent.wrappers import make_selfplay_env

    runs, clips = teachers
    kwargs = {**ENV, "dataset": str(agent_dataset.root), "clips": clips}
    vec = make_selfplay_env(DUO, 2, kwargs, 0)
    config = scene_config(DUO, **kwargs)
    bank = teacher_bank(
        teacher_runs(runs), vec.observation_space, vec.action_space, 2, config.action_mode
    )
    hp = dict(
        teachers=bank,
        schedule="intermimic",
        kappa=1,
        eps=4,
        bc_rounds=1,
        critic_rounds=1,
        ev_decay=0.0,
        ev_threshold=-1e9,  # the gate opens at the first round after the BC rounds
        n_steps=16,
        batch_size=32,
        n_epochs=1,
        seed=0,
        device="cpu",
        policy_kwargs=NET,
    )
    model = DAggerPPO("CentralValuePolicy", vec, **hp)
    model.learn(3 * 16 * 4)
    assert model.gate.opened_at is not None and model.grad_steps > 0
    save_checkpoint(model, tmp_path)
    state = json.loads((latest_checkpoint(tmp_path) / "state.json").read_text())
    assert state["algorithm"]["grad_steps"] == model.grad_steps
    again = resume(DAggerPPO("CentralValuePolicy", vec, **hp), tmp_path)
    assert (again.grad_steps, again.gate, again.num_timesteps) == (
        model.grad_steps,
        model.gate,
        model.num_timesteps,
    )
    obs = vec.reset()
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], again.predict(obs, deterministic=True)[0]
    )
    assert model.begin_round() == again.begin_round()
    assert model._dagger_rng.random() == again._dagger_rng.random()  # the round's draws
    vec.close()


def test_stage2_adapts_the_base_model_to_pair_scenes(agent_dataset, teachers, tmp_path):
    runs, _ = teachers
    out = tmp_path / "s2"
    run_stage2(
        runs,
        agent_dataset.root,
        _stage2_conf(tmp_path),
        out,
        progress=False,
        pairs=agent_dataset.root,
    )
    pair_clips = sorted(e.name for e in agent_dataset.clips if e.n_agents == 2)
    for init in ("base", "scratch", "teacher", "centralised"):
        config = json.loads((out / "adapt" / "all" / init / "config.json").read_text())
        assert config["env_id"] == (CENTRAL if init == "centralised" else PAIR)
        assert config["env_kwargs"]["clips"] == pair_clips
    tables = json.loads((out / "adaptation.json").read_text())["tables"]
    assert set(tables) == set(LABELS.values())
    summary = json.loads((out / "stage2.json").read_text())["adaptation"]
    assert summary["teacher_init"] == "t0"
    last = summary["groups"]["all"]["last_evaluations"]
    assert all(1 <= len(rows) <= 3 for rows in last.values())
    assert (out / "adaptation_curves.png").exists()
    # the 'base' init puts the base model's weights into a pair-scene model, 'scratch' none
    import torch as th
    from stable_baselines3.common.vec_env import VecNormalize

    from sb3_synagent.algos import MAPPO
    from sb3_synagent.pipeline.adaptation import _init
    from sb3_synagent.training.runs import read_weights
    from sb3_synagent.training.teachers import teacher_runs
    from sb3_synagent.wrappers import make_selfplay_env

    vec = make_selfplay_env(PAIR, 1, {**ENV, "dataset": str(agent_dataset.root)}, 0)
    vec = VecNormalize(vec, norm_obs_keys=["obs"])
    model = MAPPO("CentralValuePolicy", vec, policy_kwargs=NET, device="cpu")
    teacher = teacher_runs(runs)[0]
    _init("base", out / "base", teacher, 0, tmp_path)(model)
    want = read_weights(out / "base" / "final.zip")
    for name, value in model.policy.state_dict().items():
        assert th.equal(value, want[name]), name
    assert _init("scratch", out / "base", teacher, 0, tmp_path) is None
    # with `refit_steps`, the statistics re-fitted to the pair scene: only the first layers
    # that read the observation change, and the figures are recorded in the run folder
    _init("base", out / "base", teacher, 4, tmp_path)(model)
    first = {"mlp_extractor.policy_net.0.weight", "mlp_extractor.policy_net.0.bias"}
    first |= {n.replace("policy_net", "value_net") for n in first}
    for name, value in model.policy.state_dict().items():
        assert th.equal(value, want[name]) != (name in first), name
    refit = json.loads((tmp_path / "refit.json").read_text())
    assert refit["source"] == str(out / "base") and refit["obs"]["samples"] == 4 * 2
    vec.close()
    # `synagent eval imitation` reads the new kinds of run as any other
    from sb3_synagent.cli.main import main

    for run in (
        out / "base",
        out / "adapt" / "all" / "base",
        out / "adapt" / "all" / "centralised",
    ):
        table = tmp_path / "eval" / run.name
        args = ["eval", "imitation", "--model", str(run), "--dataset", str(agent_dataset.root)]
        env = ["--env", PAIR, "--clips", *pair_clips, "--no-pd", "--out", str(table)]
        assert main(args + env) == 0
        rows = json.loads(table.with_suffix(".json").read_text())["tables"]
        assert [r["episodes"] for r in next(iter(rows.values())) if r["group"] == "all"] == [1]


def test_a_killed_distillation_continues_from_its_checkpoint(agent_dataset, teachers, tmp_path):
    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_synagent.pipeline.runs import train_or_resume
    from sb3_synagent.training.run import TrainingInterrupted
    from sb3_synagent.training.teachers import teacher_bank, teacher_runs

    runs, clips = teachers

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= 200:
                raise KeyboardInterrupt
            return True

    from sb3_synagent.envs import make_scene
    from sb3_synagent.wrappers.selfplay import slot_space

    env = {"dataset": str(agent_dataset.root), "clips": clips}
    scene = make_scene(DUO, **{**ENV, **env})
    from sb3_synagent.envs.config import ActionConvention

    bank = teacher_bank(
        teacher_runs(runs),
        slot_space(scene),
        scene.action_space("agent_0"),
        2,
        ActionConvention("residual", 0.25, None),
    )
    scene.close()
    base = tmp_path / "base"
    args = dict(
        algo="dagger",
        env_id=DUO,
        conf=_stage2_conf(tmp_path),
        seed=0,
        env_overrides=env,
        progress=False,
        save_freq=64,
        model_kwargs={"teachers": bank},
    )
    with pytest.raises(TrainingInterrupted):
        train_or_resume(base, callbacks=[CtrlC()], **args)
    state = sorted((base / "checkpoints").glob("step_*/state.json"))[-1]
    saved = json.loads(state.read_text())["algorithm"]
    assert saved["grad_steps"] > 0
    train_or_resume(base, **args)  # the same call again, as rerunning `stage2` makes it
    assert (base / "final.zip").exists() and (base / "progress.0.csv").exists()


@pytest.mark.parametrize("value", [-1, "many", 2.5])
def test_a_bad_refit_steps_value_names_the_file_and_field(tmp_path, value):
    from sb3_synagent.pipeline.stage2 import Stage2Settings

    path = _stage2_conf(tmp_path)
    conf = yaml.safe_load(path.read_text())
    conf["stage2"]["refit_steps"] = value
    path.write_text(yaml.safe_dump(conf))
    with pytest.raises((TypeError, ValueError), match=r"stage2_test\.yml.*stage2\.refit_steps"):
        Stage2Settings.from_file(path)
    conf["stage2"]["refit_steps"] = 256
    path.write_text(yaml.safe_dump(conf))
    assert Stage2Settings.from_file(path).refit_steps == 256


def test_every_input_of_both_parts_is_checked_before_the_folder_is_claimed(
    agent_dataset, teachers, tmp_path, capsys
):
    """A pair dataset without two-person clips is found before distillation trains, and the
    failed start leaves no folder, so the corrected command is not refused as 'made with
    other settings' (items 7, 8 of the day-two issue)."""
    from sb3_synagent.cli.main import main
    from sb3_synagent.motion.merge import select_clips

    runs, clips = teachers
    solo_only = tmp_path / "solo_only"
    select_clips(agent_dataset.root, clips, solo_only)
    conf, out = _stage2_conf(tmp_path), tmp_path / "s2"
    with pytest.raises(ValueError, match="no two-person clips to adapt the base model to"):
        run_stage2(runs, agent_dataset.root, conf, out, progress=False, pairs=solo_only)
    assert not out.exists()
    # an entry value out of range in the adaptation's entry: also before anything
    (tmp_path / "bad").mkdir()
    bad = _stage2_conf(tmp_path / "bad")
    data = yaml.safe_load(bad.read_text())
    data[PAIR]["n_steps"] = 0
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=r"PairImitation-v0.n_steps' = 0: expected int > 0"):
        run_stage2(runs, agent_dataset.root, bad, out, progress=False, pairs=agent_dataset.root)
    assert not out.exists()
    # --dry-run prints the resolved plan and writes nothing
    argv = ["stage2", "--teachers", *map(str, runs), "--dataset", str(agent_dataset.root)]
    argv += ["--config", str(conf), "--out", str(out), "--pairs", str(agent_dataset.root)]
    assert main([*argv, "--dry-run", "--device", "cpu"]) == 0
    text = capsys.readouterr().out
    assert "stage: stage2" in text and "pair groups:" in text and "device: cpu" in text
    assert "dry run: nothing trained or written" in text and not out.exists()


def test_an_interrupted_and_resumed_run_does_the_rounds_of_an_uninterrupted_one(
    agent_dataset, teachers, tmp_path
):
    """Ctrl-C in the middle of a rollout: the checkpoint is the rollout's start, so the
    resumed run ends at its total (not past it) with the same rounds and DAgger weights per
    round as a run never stopped (item 11 of the day-two issue)."""
    import csv

    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_synagent.callbacks.dagger import DAggerSchedule
    from sb3_synagent.envs import make_scene
    from sb3_synagent.envs.config import ActionConvention
    from sb3_synagent.pipeline.runs import train_or_resume
    from sb3_synagent.training.run import TrainingInterrupted
    from sb3_synagent.training.teachers import teacher_bank, teacher_runs
    from sb3_synagent.wrappers.selfplay import slot_space

    runs, clips = teachers
    env = {"dataset": str(agent_dataset.root), "clips": clips}
    scene = make_scene(DUO, **{**ENV, **env})
    bank = teacher_bank(
        teacher_runs(runs), slot_space(scene), scene.action_space("agent_0"), 2,
        ActionConvention("residual", 0.25, None),
    )  # fmt: skip
    scene.close()
    # a rollout is 2 scenes x 2 agents x 32 steps = 128 agent steps; 512 in all: 4 rounds
    conf = _stage2_conf(tmp_path, n_timesteps=512, schedule="prose", kappa=0, eps=4)

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 200:  # round 1, 72 steps into its rollout
                raise KeyboardInterrupt
            return True

    def rows(run):
        out = []
        for path in sorted(run.glob("progress*.csv"), key=lambda p: p.name != "progress.0.csv"):
            out += [r for r in csv.DictReader(open(path)) if r.get("dagger/round")]
        return [
            (int(float(r["dagger/round"])), float(r["dagger/beta"]), float(r["dagger/w_policy"]))
            for r in out
        ]

    args = dict(algo="dagger", env_id=DUO, conf=conf, seed=0, env_overrides=env,
                progress=False, save_freq=10_000, model_kwargs={"teachers": bank})  # fmt: skip
    whole = train_or_resume(tmp_path / "whole", callbacks=[DAggerSchedule()], **args)
    stopped = tmp_path / "stopped"
    with pytest.raises(TrainingInterrupted):
        train_or_resume(stopped, callbacks=[DAggerSchedule(), CtrlC()], **args)
    state = json.loads(sorted((stopped / "checkpoints").glob("step_*/state.json"))[-1].read_text())
    assert state["num_timesteps"] == 128  # the interrupted rollout's start
    train_or_resume(stopped, callbacks=[DAggerSchedule()], **args)
    final = json.loads(sorted((stopped / "checkpoints").glob("step_*/state.json"))[-1].read_text())
    assert final["num_timesteps"] == 512  # its total, not past it
    assert (
        rows(stopped)
        == rows(whole)
        == [(0, 1.0, 0.0), (1, 0.75, 0.25), (2, 0.5, 0.5), (3, 0.25, 0.75)]
    )
