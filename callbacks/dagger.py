"""``DAggerSchedule``: logs each round's teacher probability and loss weights.

The schedule itself is an object the algorithm holds
(:class:`~sb3_synagent.algos.schedules.RoundSchedule`, ``DAggerPPO(round_schedule=...)``):
the algorithm sets the round's beta and weights at the start of every rollout and update (so a
bare ``learn`` schedules correctly), and this callback records the ones that were used, with
the rollout's figures: ``dagger/round``, ``dagger/beta``, ``dagger/w_policy``,
``dagger/w_value``, ``dagger/w_bc``, ``dagger/teacher_fraction`` (the share of samples the
teachers actually executed) and whatever the schedule adds (the built-in one:
``dagger/ev_ema`` and ``dagger/actor_gate``, 1 once the ``intermimic`` gate opened). To drive
another schedule, subclass ``RoundSchedule``, not this callback.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback


class DAggerSchedule(BaseCallback):
    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "weights" in cls.__dict__:  # the old way to drive a schedule: it would be ignored
            raise TypeError(
                f"{cls.__name__} overrides DAggerSchedule.weights, which no longer drives the "
                "schedule: subclass sb3_synagent.algos.schedules.RoundSchedule and pass it as "
                "DAggerPPO(round_schedule=...)"
            )

    def _on_rollout_end(self) -> None:
        model = self.model
        w = model.weights  # type: ignore[attr-defined]
        self.logger.record("dagger/round", model.round)  # type: ignore[attr-defined]
        for name, value in w.as_dict().items():
            self.logger.record("dagger/" + ("beta" if name == "beta" else f"w_{name}"), value)
        acted = model.rollout_buffer.extras["teacher_acted"]  # type: ignore[attr-defined]
        self.logger.record("dagger/teacher_fraction", float(np.mean(acted)))
        for name, value in model.round_schedule.log_values().items():  # type: ignore[attr-defined]
            self.logger.record(f"dagger/{name}", value)

    def _on_step(self) -> bool:
        return True
