"""Evaluation callbacks: ``evaluations.csv`` during training, and Optuna's trial reports."""

from __future__ import annotations

import csv

import gymnasium as gym
import optuna
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.logger import Logger

from sb3_synagent.callbacks.evaluation import ImitationEval, TrialEval

SOLO = "SynAgent/SoloImitation-v0"


def _model(dataset):
    kwargs = {"dataset": str(dataset.root), "hands": "none", "action_mode": "residual"}
    env = gym.make(SOLO, **kwargs)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=16,
        batch_size=16,
        n_epochs=1,
        seed=0,
        policy_kwargs={"net_arch": [16]},
        device="cpu",
    )
    model.set_logger(Logger(None, []))
    return model, kwargs


def test_evaluations_csv_has_the_pd_bar_and_one_row_per_evaluation(agent_dataset, tmp_path):
    model, kwargs = _model(agent_dataset)
    callback = ImitationEval(SOLO, kwargs, eval_freq=16, run_dir=tmp_path)
    model.learn(48, callback=callback)
    rows = list(csv.DictReader(open(tmp_path / "evaluations.csv")))
    assert [r["actor"] for r in rows] == ["reference_pd", "policy", "policy", "policy"]
    assert [int(r["timesteps"]) for r in rows] == [0, 16, 32, 48]
    for r in rows:
        assert 0.0 <= float(r["succ_rate"]) <= 1.0 and float(r["ep_len"]) >= 1
    assert [h["timesteps"] for h in callback.history] == [16, 32, 48]


def test_trial_eval_reports_each_evaluation_and_prunes(agent_dataset):
    model, kwargs = _model(agent_dataset)
    study = optuna.create_study(direction="maximize", pruner=optuna.pruners.NopPruner())
    trial = study.ask()
    callback = TrialEval(trial, SOLO, kwargs, eval_freq=16)
    model.learn(32, callback=callback)
    callback.close()
    study.tell(trial, callback.last)
    done = study.trials[0]
    assert sorted(done.intermediate_values) == [16, 32]
    assert done.value == pytest.approx(done.intermediate_values[32])

    # a pruner that stops anything below an unreachable return: pruned at the first report
    model, kwargs = _model(agent_dataset)
    study = optuna.create_study(
        direction="maximize", pruner=optuna.pruners.ThresholdPruner(lower=1e9)
    )
    trial = study.ask()
    callback = TrialEval(trial, SOLO, kwargs, eval_freq=16)
    with pytest.raises(optuna.TrialPruned, match="pruned at 16 steps"):
        model.learn(64, callback=callback)
    callback.close()
    assert model.num_timesteps < 64
