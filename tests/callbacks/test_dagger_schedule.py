"""The DAgger schedule callback records each round's beta, weights and teacher share."""

from __future__ import annotations

import csv

import pytest
from stable_baselines3.common.logger import configure

from sb3_synagent.callbacks.dagger import DAggerSchedule
from tests.algos.test_dagger import _model, _vec


def test_schedule_callback_logs_every_weight(agent_dataset, tmp_path):
    vec = _vec(agent_dataset.root)
    model = _model(vec, kappa=-50, eps=100)  # beta 0.5, then 0.49
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(2 * model.n_steps * model.n_envs, callback=DAggerSchedule())
    vec.close()
    rows = list(csv.DictReader(open(tmp_path / "progress.csv")))
    assert [float(r["dagger/beta"]) for r in rows] == pytest.approx([0.5, 0.49])
    assert [float(r["dagger/w_policy"]) for r in rows] == pytest.approx([0.5, 0.51])
    assert [float(r["dagger/w_bc"]) for r in rows] == pytest.approx([0.5, 0.49])
    assert all(float(r["dagger/w_value"]) == 1.0 for r in rows)
    assert [int(float(r["dagger/round"])) for r in rows] == [0, 1]
    for r in rows:  # 120 draws a round at about half
        assert 0.3 < float(r["dagger/teacher_fraction"]) < 0.7
    # SB3 writes an update's figures with the next rollout's row
    assert rows[0]["train/bc_mse"] == "" and float(rows[1]["train/bc_mse"]) > 0


def test_the_old_way_to_drive_a_schedule_is_refused_saying_the_new_one():
    with pytest.raises(TypeError, match="subclass sb3_synagent.algos.schedules.RoundSchedule"):

        class Mine(DAggerSchedule):
            def weights(self):
                return None
